"""A block module whose package is missing is skipped, not fatal: the graphs that do not use
it still load (a broken install, or a plugin's optional dependency)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from ultrafine.runtime.registry import UnknownBlockType

# numba is a core dependency; a broken install without it loses perception v2 and the
# compiled EVT3 decoder, not the graphs that use neither (the Batcher falls back to numpy)
WITHOUT_NUMBA = """
import sys
sys.modules["numba"] = None  # import numba now fails as if it were not installed
from ultrafine.runtime.loader import load_graph
from ultrafine.runtime.registry import SKIPPED, resolve
graph = load_graph("graphs/sim-closed-loop.yaml")
assert "camera" in graph.blocks
missing = "needs 'numba', which is not installed"
assert set(SKIPPED.values()) == {missing}, SKIPPED
assert {"ultrafine.drivers.eventfiles.evt3_numba",
        "ultrafine.blocks.perception.event_star_tracker"} <= set(SKIPPED), SKIPPED
v2 = "ultrafine.blocks.perception.event_"
compiled = {"ultrafine.drivers.eventfiles.evt3_numba", "ultrafine.blocks.perception.batch_kernels"}
assert all(m in compiled or m.startswith(v2) for m in SKIPPED), SKIPPED
try:
    resolve("NoSuchBlock")
except LookupError as exc:
    print(exc)
"""


def test_graphs_load_without_an_optional_package():
    done = subprocess.run(
        [sys.executable, "-c", WITHOUT_NUMBA],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=Path(__file__).resolve().parents[2],
    )
    assert done.returncode == 0, done.stderr
    assert "evt3_numba was skipped: it needs 'numba'" in done.stdout


def test_unknown_type_is_still_an_error():
    try:
        from ultrafine.runtime.registry import resolve

        resolve("EventCameraSimm")
    except UnknownBlockType as exc:
        assert exc.suggestion == "EventCameraSim"
    else:
        raise AssertionError("an unknown block type resolved")
