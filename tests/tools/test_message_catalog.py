"""``ultrafine messages``: docs/messages.md is what ``--json`` lists, and the schemas tell the
truth: every message a live closed-loop graph sends has the declared dtypes and shapes."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from ultrafine.runtime.execution.runner import run_graph
from ultrafine.runtime.loading.loader import load_graph
from ultrafine.runtime.message_schema import as_markdown
from ultrafine.runtime.recording.read import read_messages
from ultrafine.runtime.wire import decode, dtype_to_json
from ultrafine.tools.message_catalog import our_message_types

ROOT = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-m", "ultrafine.tools.cli", "messages"]


@pytest.fixture(scope="module")
def listed() -> list[dict]:
    done = subprocess.run(CLI + ["--json"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_the_doc_is_the_list(listed):
    doc = (ROOT / "docs" / "messages.md").read_text()
    assert doc == as_markdown(listed), "docs/messages.md is stale: ultrafine messages --markdown"
    wire = (ROOT / "docs" / "wire-format.md").read_text()
    assert "[messages.md](messages.md)" in wire


def test_every_type_is_listed_with_its_version_and_fields(listed):
    types = {s["type"]: s for s in listed}
    assert set(types) == set(our_message_types())
    for name, cls in our_message_types().items():
        assert types[name]["version"] == cls.VERSION
        assert [f["name"] for f in types[name]["fields"]][0] == "t_us"
    events = {f["name"]: f for f in types["ultrafine/EventPacket"]["fields"]}["events"]
    assert events["dtype"]["names"] == ["x", "y", "p", "t"]
    text = subprocess.run(CLI, capture_output=True, text=True, timeout=120).stdout
    assert "ultrafine/StageCommand v3:" in text and "ttl_ms: float [ms]" in text


def _rank(shape: str) -> tuple:
    return tuple(re.findall(r"\w+", shape))


# the closed loop: events to stage commands and the harmonic model; perception v2's messages
@pytest.mark.parametrize(
    "name, least", [("sim-closed-loop-realistic", 11), ("sim-open-loop-v2", 6)]
)
def test_a_live_graph_sends_what_the_schemas_say(tmp_path, listed, name, least):
    graph = load_graph(ROOT / "graphs" / f"{name}.yaml", duration_s=0.5, extra_record=["all"])
    assert run_graph(graph, tmp_path / "run", quiet=True).exit_code == 0
    fields = {s["type"]: {f["name"]: f for f in s["fields"]} for s in listed}
    kinds = {"int": int, "float": float, "bool": bool, "string": str}
    seen = set()
    for rec in read_messages(tmp_path / "run" / "recording.mcap"):
        msg = decode(rec.data)
        seen.add(msg.TYPE_NAME)
        for name, f in fields[msg.TYPE_NAME].items():
            value = getattr(msg, name)
            where = f"{rec.topic} {msg.TYPE_NAME}.{name}"
            if f["kind"] == "array":
                if value is None:
                    continue
                assert dtype_to_json(value.dtype) == f["dtype"], where
                dims = _rank(f["shape"])
                assert value.ndim == len(dims), where
                fixed = [(got, int(d)) for got, d in zip(value.shape, dims, strict=True)
                         if d.isdigit()]
                assert all(got == d for got, d in fixed), where
            elif f["dtype"] in kinds:
                want = kinds[f["dtype"]]
                ok = isinstance(value, want) and not (want is not bool and isinstance(value, bool))
                assert ok or (want is float and isinstance(value, int)), (where, value)
    assert len(seen) >= least, seen
