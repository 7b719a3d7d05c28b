"""Golden-trace regression: the tracker, fed the detector output recorded from the open-loop
simulation, reproduces the tracker output recorded in that same run, byte for byte."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ultrafine.runtime.execution.runner import run_graph
from ultrafine.runtime.loading.loader import load_graph
from ultrafine.runtime.loading.problems import GraphError
from ultrafine.runtime.recording.read import read_messages
from ultrafine.runtime.wire import decode

REPLAY = """
name: replay-tracker
clock: virtual
blocks:
  - {{name: detector, type: RecordingSource, params: {{path: "{path}", port: detector.stars}}}}
  - {{name: tracker, type: StarTracker, params: {params}}}
connections:
  - {{from: detector.out, to: tracker.stars}}
record: {{ports: [detector.out, tracker.estimate]}}
"""


@pytest.fixture(scope="module")
def recorded(
    tmp_path_factory,
):
    """A short sim-open-loop run recording the detector's and the tracker's outputs."""
    repo = Path(__file__).resolve().parents[3]
    out = tmp_path_factory.mktemp("sim")
    graph = load_graph(
        repo / "graphs/sim-open-loop.yaml",
        duration_s=2.5,
        extra_record=["detector.stars", "tracker.estimate"],
    )
    assert run_graph(graph, out, quiet=True).exit_code == 0
    return graph, out / "recording.mcap"


def _replay(tmp_path, graph, recording):
    params = json.dumps(graph.blocks["tracker"].params)  # the tracker exactly as it ran
    path = tmp_path / "replay.yaml"
    path.write_text(REPLAY.format(path=recording, params=params))
    out = tmp_path / "replay"
    assert run_graph(load_graph(path), out, quiet=True).exit_code == 0
    return out / "recording.mcap"


def _trace(path, topic):
    return [(m.log_time_us, m.data) for m in read_messages(path, {topic})]


def test_replayed_detector_output_reproduces_the_tracker_output_exactly(tmp_path, recorded):
    graph, recording = recorded
    golden = _trace(recording, "tracker.estimate")
    estimates = [decode(data) for _, data in golden]
    assert len(golden) >= 20
    assert sum(e.valid for e in estimates) >= 15  # it tracked: the trace is not trivial
    replayed = _replay(tmp_path, graph, recording)
    assert _trace(replayed, "tracker.estimate") == golden  # same bytes at the same times
    # the source emitted each recorded message, unchanged, at its recorded graph time
    assert _trace(replayed, "detector.out") == _trace(recording, "detector.stars")


def test_a_changed_input_changes_the_trace(tmp_path, recorded):
    """The comparison can fail: a tracker with other parameters gives other bytes."""
    graph, recording = recorded
    params = graph.blocks["tracker"].params
    latency_ms = params["latency_ms"]
    params["latency_ms"] = latency_ms - 5.0
    try:
        replayed = _replay(tmp_path, graph, recording)
    finally:
        params["latency_ms"] = latency_ms
    assert _trace(replayed, "tracker.estimate") != _trace(recording, "tracker.estimate")


def test_replay_source_type_comes_from_the_recording_and_is_checked(tmp_path, recorded):
    _, recording = recorded
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "blocks:\n"
        f"  - {{name: src, type: RecordingSource, params: {{path: '{recording}', "
        "port: tracker.estimate}}\n"
        "  - {name: tracker, type: StarTracker}\n"
        "connections:\n"
        "  - {from: src.out, to: tracker.stars}\n"
    )
    with pytest.raises(
        GraphError,
        match=r"bad\.yaml:5: type mismatch: src\.out carries "
        r"TranslationEstimate but tracker\.stars expects StarList",
    ):
        load_graph(bad)
    bad.write_text(bad.read_text().replace("port: tracker.estimate", "port: nope.out"))
    with pytest.raises(GraphError, match=r"bad\.yaml:2: block 'src': .* has no topic 'nope\.out'"):
        load_graph(bad)
