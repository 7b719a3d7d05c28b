"""MCAP recordings: what a recorded run writes, and reading files cut short or damaged."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader

from ultrafine.runtime.execution.runner import run_graph
from ultrafine.runtime.loading.loader import GraphError, load_graph
from ultrafine.runtime.messages import Scalar, Vector
from ultrafine.runtime.recording.json_mirror import mirror
from ultrafine.runtime.recording.read import RecordingError, read_messages, scan
from ultrafine.runtime.recording.writer import MESSAGE_ENCODING, SCHEMA_ENCODING, Recorder
from ultrafine.runtime.wire import decode, encode

CLI = [sys.executable, "-m", "ultrafine.tools.cli"]

GRAPH = """
name: rec
clock: virtual
duration_s: 1.0
blocks:
  - {name: sine, type: SineSource, params: {rate_hz: 50.0}}
  - {name: gain, type: Gain, params: {k: 2.0}}
  - {name: stats, type: SignalStats}
connections:
  - {from: sine.out, to: gain.inp}
  - {from: gain.out, to: stats.inp}
RECORD
"""


def _graph(tmp_path, record: str, **kw):
    path = tmp_path / "g.yaml"
    path.write_text(GRAPH.replace("RECORD", record))
    return load_graph(path, **kw)


def test_a_recorded_run_holds_every_message_indexed_and_decodable(tmp_path):
    graph = _graph(tmp_path, "record: {ports: [sine.out, gain.out]}")
    outcome = run_graph(graph, tmp_path / "run", quiet=True)
    assert outcome.exit_code == 0
    path = tmp_path / "run" / "recording.mcap"
    got = list(read_messages(path))
    assert [m.topic for m in got[:2]] == ["sine.out", "gain.out"]  # publication order
    assert len(got) == 100 and {m.encoding for m in got} == {MESSAGE_ENCODING}
    sines = [decode(m.data) for m in got if m.topic == "sine.out"]
    gains = [decode(m.data) for m in got if m.topic == "gain.out"]
    assert [m.t_us for m in sines] == [k * 20_000 for k in range(50)]
    assert [g.value for g in gains] == [2.0 * s.value for s in sines]
    assert [m.log_time_us for m in got if m.topic == "sine.out"] == [s.t_us for s in sines]
    # the indexed reader of the mcap package: summary, statistics, chunk index
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary.statistics.message_count == 100
        assert summary.chunk_indexes and summary.statistics.schema_count == 1
        (schema,) = summary.schemas.values()
        assert schema.name == "ultrafine/Scalar" and schema.encoding == SCHEMA_ENCODING
        described = json.loads(schema.data)
        assert described["version"] == 1 and [f["name"] for f in described["fields"]] == [
            "t_us",
            "value",
        ]
        topics = {c.topic: c.metadata for c in summary.channels.values()}
        assert topics["gain.out"]["block"] == "gain" and topics["gain.out"]["version"] == "1"
        assert len(list(reader.iter_messages(topics=["gain.out"]))) == 50
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run["graph"]["record"]["ports"] == ["sine.out", "gain.out"]


def test_record_all_and_the_cli_option_and_a_path_of_ones_own(tmp_path):
    graph = _graph(tmp_path, "record: {path: sub/x.mcap, ports: all, flush_s: 0.2}")
    assert graph.record.ports == [("sine", "out"), ("gain", "out")]
    assert graph.record.path == "sub/x.mcap" and graph.record.flush_s == 0.2
    graph = _graph(tmp_path, "", extra_record=["gain.out"])
    assert graph.record.ports == [("gain", "out")] and graph.record.path == "recording.mcap"
    assert _graph(tmp_path, "").record is None


@pytest.mark.parametrize(
    "record,expected",
    [
        ("record: {ports: [gain.bogus]}", ":12: block 'gain' (Gain) has no output 'bogus'"),
        ("record: [nope.out]", ":12: unknown block 'nope' in 'nope.out'"),
        ("record: {ports: all, flush_s: 0}", ":12: flush_s must be a positive number, got 0"),
        ("record: {ports: all, every: 3}", ":12: unknown key 'every' in record"),
        ("record: {path: x.mcap}", ":12: record needs ports"),
    ],
)
def test_record_section_errors_name_file_and_line(tmp_path, record, expected):
    with pytest.raises(GraphError) as err:
        _graph(tmp_path, record)
    assert f"{tmp_path / 'g.yaml'}{expected}" in str(err.value)


def test_run_record_option_with_an_unknown_port_is_a_usage_error(tmp_path, repo):
    r = subprocess.run(
        CLI + ["run", str(repo / "graphs/demo-one-process.yaml"), "--record", "gain.ot"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2
    assert "demo-one-process.yaml:1: block 'gain' (Gain) has no output 'ot'" in r.stderr


def _three_chunks(path) -> list[bytes]:
    """A recording of three flushed chunks (and a summary), and the payloads it holds."""
    rec = Recorder(path, flush_s=60.0)
    rec.add_topic("a.out")
    payloads = []
    for k in range(30):
        msg = Vector(t_us=k, values=np.arange(k, dtype=np.float64))
        rec.write("a.out", msg, k)
        payloads.append(bytes(encode(msg)))
        if k % 10 == 9:
            rec.flush()
    rec.close()
    return payloads


def test_a_file_cut_anywhere_reads_up_to_its_last_complete_chunk(tmp_path):
    full = tmp_path / "full.mcap"
    payloads = _three_chunks(full)
    data = full.read_bytes()
    assert scan(full).complete
    seen = set()
    for cut in range(8, len(data), 37):
        part = tmp_path / "cut.mcap"
        part.write_bytes(data[:cut])
        found = scan(part)
        assert not found.complete and found.end <= cut
        got = [m.data for m in read_messages(part)]
        assert got == payloads[: len(got)] and len(got) % 10 == 0  # whole chunks only
        seen.add(len(got))
    assert seen == {0, 10, 20, 30}


def test_damaged_or_foreign_files_are_clear_errors(tmp_path):
    full = tmp_path / "full.mcap"
    _three_chunks(full)
    data = bytearray(full.read_bytes())
    data[200] ^= 0xFF  # inside the first chunk's compressed data
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(RecordingError, match=r"bad\.mcap: byte \d+: damaged record"):
        list(read_messages(bad))
    other = tmp_path / "other.mcap"
    other.write_bytes(b"%YAML not a recording at all")
    with pytest.raises(RecordingError, match=r"other\.mcap: byte 0: not an MCAP file"):
        scan(other)
    with pytest.raises(RecordingError, match="cannot read"):
        scan(tmp_path / "missing.mcap")


def test_a_late_message_after_close_is_ignored(tmp_path):
    rec = Recorder(tmp_path / "r.mcap")
    rec.add_topic("x.out")
    rec.write("x.out", Scalar(t_us=1, value=1.0), 1)
    rec.close()
    rec.write("x.out", Scalar(t_us=2, value=2.0), 2)
    rec.close()
    assert [decode(m.data).value for m in read_messages(tmp_path / "r.mcap")] == [1.0]


def test_inspect_reports_topics_counts_rates_and_duration(tmp_path):
    graph = _graph(tmp_path, "record: {ports: [sine.out, gain.out]}")
    run_graph(graph, tmp_path / "run", quiet=True)
    path = tmp_path / "run" / "recording.mcap"
    r = subprocess.run(CLI + ["inspect", str(path), "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["format"] == "mcap" and info["complete"] and info["messages"] == 100
    assert info["duration_s"] == pytest.approx(0.98)
    (gain, sine) = info["topics"]
    assert gain["topic"] == "gain.out" and gain["type"] == "ultrafine/Scalar"
    assert gain["messages"] == 50 and gain["rate_hz"] == pytest.approx(50.0)
    text = subprocess.run(CLI + ["inspect", str(path)], capture_output=True, text=True).stdout
    assert "gain.out" in text and "ultrafine/Scalar v1" in text and "50.00" in text
    (tmp_path / "junk.mcap").write_bytes(b"junk")
    r = subprocess.run(CLI + ["inspect", str(tmp_path / "junk.mcap")], capture_output=True)
    assert r.returncode == 2 and b"byte 0: not an MCAP file" in r.stderr


def test_foxglove_mirrors_are_strict_json_channels_with_a_json_schema(tmp_path):
    graph = _graph(tmp_path, "record: {ports: [gain.out], foxglove: true}")
    run_graph(graph, tmp_path / "run", quiet=True)
    path = tmp_path / "run" / "recording.mcap"
    got = list(read_messages(path))
    raw = [decode(m.data) for m in got if m.topic == "gain.out"]
    mirrored = [json.loads(m.data) for m in got if m.topic == "gain.out/json"]
    assert {m.encoding for m in got if m.topic == "gain.out/json"} == {"json"}
    assert mirrored == [{"t_us": m.t_us, "value": m.value} for m in raw] and len(raw) == 50
    with open(path, "rb") as f:
        schemas = {s.encoding: s for s in make_reader(f).get_summary().schemas.values()}
    described = json.loads(schemas["jsonschema"].data)
    assert described["properties"]["value"] == {"type": ["number", "null"]}


def test_a_mirror_drops_big_arrays_and_writes_nan_as_null():
    small = mirror(Vector(t_us=3, values=np.array([1.0, np.nan])))
    assert json.loads(small) == {"t_us": 3, "values": [1.0, None]}
    assert json.loads(mirror(Vector(t_us=3, values=np.zeros(1000)))) == {"t_us": 3}
    assert b"NaN" not in mirror(Scalar(t_us=0, value=float("nan")))


def test_messages_of_a_foreign_version_or_type_are_refused_and_counted(tmp_path):
    path = tmp_path / "r.mcap"
    recorder = Recorder(path, flush_s=60.0)
    ours = bytes(encode(Scalar(t_us=10, value=1.0)))
    # the header is JSON: a foreign peer's Scalar of version 2, and a type we do not know
    foreign = ours.replace(b'"version":%d,' % Scalar.VERSION, b'"version":2,')
    unknown = ours.replace(b"ultrafine/Scalar", b"ultrafine/Scalaz")
    assert foreign != ours and unknown != ours
    assert recorder.write_encoded("a.out", ours, None) is True
    assert recorder.write_encoded("a.out", foreign, None) is False
    assert recorder.write_encoded("a.out", unknown, None) is False
    assert recorder.write_encoded("b.out", foreign, None) is False
    recorder.close()
    assert recorder.refused == {"a.out": 2, "b.out": 1}
    got = list(read_messages(path))
    assert [(m.topic, decode(m.data).value) for m in got] == [("a.out", 1.0)]
    with open(path, "rb") as f:
        metadata = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert metadata["ultrafine.refused"] == {"a.out": "2", "b.out": "1"}
