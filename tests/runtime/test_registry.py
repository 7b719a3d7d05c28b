"""Block types come from entry points: every block of ours is registered under its type name,
a graph imports only the modules of the types it uses, and a block whose module needs a
missing package is an unknown type that says so, while the graphs that do not use it load."""

from __future__ import annotations

import importlib
import pkgutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

from ultrafine.runtime.block import Block
from ultrafine.runtime.registry import GROUP, UnknownBlockType, resolve, type_name

ROOT = Path(__file__).resolve().parents[2]


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT
    )


def test_every_block_of_ours_is_an_entry_point_named_by_its_type():
    package = importlib.import_module("ultrafine.blocks")
    defined = {}
    for info in pkgutil.walk_packages(package.__path__, prefix="ultrafine.blocks."):
        module = importlib.import_module(info.name)
        for obj in vars(module).values():
            if isinstance(obj, type) and issubclass(obj, Block) and obj.__module__ == info.name:
                defined[type_name(obj)] = f"{obj.__module__}:{obj.__qualname__}"
    registered = {
        ep.name: ep.value
        for ep in metadata.entry_points(group=GROUP)
        if ep.value.startswith("ultrafine.blocks.")
    }
    assert registered == defined, "pyproject.toml's [project.entry-points] and blocks/ differ"


LAZY = """
import sys
from ultrafine.runtime.loading.loader import load_graph
graph = load_graph("graphs/sim-closed-loop.yaml")
assert "stage" in graph.blocks
loaded = [m for m in ("canopen", "can", "ultrafine.blocks.stage.can_stage",
                      "ultrafine.blocks.monitor.monitor") if m in sys.modules]
print("loaded:", loaded)
"""


def test_a_graph_loads_only_the_blocks_it_uses():
    done = _run(LAZY)
    assert done.returncode == 0, done.stderr
    assert "loaded: []" in done.stdout


WITHOUT_NUMBA = """
import sys
sys.modules["numba"] = None  # import numba now fails as if it were not installed
from ultrafine.runtime.loading.loader import load_graph
from ultrafine.runtime.registry import resolve
graph = load_graph("graphs/demo-two-process.yaml")  # no compiled block in it
assert "gain" in graph.blocks
for name in ("EventStarTracker", "EventCameraSim"):
    try:
        resolve(name)
    except LookupError as exc:
        print(exc)
"""


def test_graphs_load_without_an_optional_package():
    done = _run(WITHOUT_NUMBA)
    assert done.returncode == 0, done.stderr
    assert "'EventStarTracker': its module ultrafine.blocks.perception.event_star_tracker" in (
        done.stdout
    )
    assert "'EventCameraSim': its module ultrafine.blocks.sim.event_camera" in done.stdout
    assert done.stdout.count("needs 'numba', which is not installed") == 2


def test_unknown_type_is_still_an_error():
    with pytest.raises(UnknownBlockType) as caught:
        resolve("EventCameraSimm")
    assert caught.value.suggestion == "EventCameraSim"


def test_a_path_names_a_block_outside_the_registry():
    assert resolve("ultrafine.blocks.signals.arithmetic:Gain").__name__ == "Gain"
    with pytest.raises(UnknownBlockType, match="not a Block subclass"):
        resolve("ultrafine.runtime.registry:GROUP")
