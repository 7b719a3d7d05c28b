"""The AEDAT 4 reader on the recorded DVXplorer file and on files built byte for byte."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from event_fixtures import EVENTS as FIXTURES
from event_fixtures import need

from ultrafine.blocks.messages.events import EVENT_DTYPE
from ultrafine.drivers.eventfiles.aedat4 import Aedat4Reader, open_aedat4
from ultrafine.drivers.eventfiles.errors import EventFileError

pytest.importorskip("lz4")
from aedat4_build import (  # noqa: E402
    MAGIC,
    build,
    compress,
    event_body,
    ioheader,
    packet,
    stream_xml,
)
from aedat4_build import random_events as events  # noqa: E402

DVX = FIXTURES / "dvxplorer_sample.aedat4"
# dv-processing 2.0.4's MonoCameraRecording gives these for the DVXplorer file (the
# event-for-event comparison is in test_aedat4_dv.py)
DVX_COUNT, DVX_FIRST = 111_954, [(154, 204, 0, 1605537493718345), (149, 206, 0, 1605537493718348)]


def read(path, chunk_events: int = 1 << 20) -> np.ndarray:
    parts = list(open_aedat4(path, chunk_events))
    return np.concatenate(parts) if parts else np.zeros(0, EVENT_DTYPE)


def write(tmp_path: Path, data: bytes, name: str = "f.aedat4") -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


def test_dvxplorer_recording():
    with open_aedat4(need(DVX), 4096) as r:
        assert (r.format, r.width, r.height, r.header.compression) == ("AEDAT4", 320, 240, "LZ4")
        assert sorted(s.type_id for s in r.header.streams.values()) == ["EVTS", "IMUS", "TRIG"]
        parts = list(r)
        assert len(r.triggers) == 0
    assert all(0 < len(p) <= 4096 for p in parts)
    ev = np.concatenate(parts)
    assert ev.dtype == EVENT_DTYPE and len(ev) == DVX_COUNT
    assert ev[:2].tolist() == DVX_FIRST
    assert np.all(np.diff(ev["t"]) >= 0)
    assert ev["x"].max() < 320 and ev["y"].max() < 240
    assert np.array_equal(read(DVX), ev)  # chunking changes nothing


@pytest.mark.parametrize("compression", ["none", "LZ4", "ZSTD"])
def test_round_trip_every_compression(tmp_path, compression):
    if compression == "ZSTD":
        pytest.importorskip("zstandard")
    ev = events(3000, 640, 480)
    data = build(ev, width=640, height=480, compression=compression, other_streams=True)
    path = write(tmp_path, data)
    got = read(path, chunk_events=700)
    assert np.array_equal(got, ev)
    with Aedat4Reader(path) as r:
        assert (r.width, r.height, r.stream_id) == (640, 480, 0)


def test_picks_the_event_stream_whatever_its_id(tmp_path):
    ev = events(50)
    xml = stream_xml({0: ("IMUS", 0, 0), 4: ("EVTS", 346, 260)})
    data = MAGIC + ioheader("LZ4", xml) + packet(0, b"not decoded") + packet(4, compress(
        event_body(ev), "LZ4"
    ))  # fmt: skip
    path = write(tmp_path, data)
    with open_aedat4(path) as r:
        assert (r.stream_id, r.width, r.height) == (4, 346, 260)
        assert np.array_equal(np.concatenate(list(r)), ev)


def test_bad_heads(tmp_path):
    cases = {
        b"#!AER-DAT3.1\r\n": "not an AEDAT 4.0 file",
        MAGIC + b"\x01": "file ends before the header size",
        MAGIC + b"\xff\xff\x00\x00" + b"\0" * 10: "header size 65535 bytes",
        MAGIC + b"\x10\x00\x00\x00" + bytes(range(16)): "bad IOHeader",
        MAGIC + ioheader("LZ4", "<dv><node"): "bad XML stream description",
        MAGIC + ioheader("LZ4", stream_xml({1: ("IMUS", 0, 0)})): "no event \\(EVTS\\) stream",
        MAGIC + ioheader("LZ4", stream_xml({0: ("EVTS", 0, 0)})): "no sizeX/sizeY",
    }
    for i, (data, message) in enumerate(cases.items()):
        path = write(tmp_path, data, f"bad{i}.aedat4")
        with pytest.raises(EventFileError, match=message) as err:
            read(path)
        assert str(path) in str(err.value)


def test_truncated_recording_names_the_packet(tmp_path):
    data = need(DVX).read_bytes()
    # the first event packet starts at byte 2334 and is 8 + 7949 bytes long
    for cut, offset, message in [
        (2334 + 4, 2334, "file ends inside a packet header"),
        (2334 + 500, 2334, "claims 7949 bytes; 492 remain"),
    ]:
        with pytest.raises(EventFileError, match=message) as err:
            read(write(tmp_path, data[:cut], f"cut{cut}.aedat4"))
        assert err.value.offset == offset


def test_cut_inside_the_index_table_keeps_every_event(tmp_path):
    data = need(DVX).read_bytes()
    assert len(read(write(tmp_path, data[:-100]))) == DVX_COUNT


def test_damaged_packets(tmp_path):
    ev = events(10)
    head = MAGIC + ioheader("LZ4", stream_xml({0: ("EVTS", 320, 240)}))
    body = event_body(ev)
    outside = ev.copy()
    outside["x"][3] = 320
    cases = {
        packet(0, b"\x04\x22\x4d\x18garbage"): "cannot decompress a LZ4 packet",
        packet(0, compress(body[:40], "LZ4")): "bad event packet",
        packet(0, compress(body.replace(b"EVTS", b"FRME"), "LZ4")): "identifier b'FRME'",
        packet(0, compress(event_body(outside), "LZ4")): r"\(320, \d+\) lies outside the 320x240",
        packet(0, b"")[:8]: "claims 0 bytes",
    }
    for i, (pkt, message) in enumerate(cases.items()):
        with pytest.raises(EventFileError, match=message) as err:
            read(write(tmp_path, head + pkt, f"d{i}.aedat4"))
        assert err.value.offset == len(head)


def test_missing_codec_names_what_to_install(tmp_path, monkeypatch):
    path = write(tmp_path, build(events(10), compression="LZ4"))
    monkeypatch.setitem(sys.modules, "lz4.frame", None)  # as if lz4 were not installed
    with pytest.raises(
        EventFileError, match=r"LZ4-compressed .* pip install 'ultrafine\[aedat4\]'"
    ):
        open_aedat4(path)


def test_fuzzed_files_never_escape_the_error_type(tmp_path):
    """Random byte damage: the reader decodes or raises EventFileError, nothing else."""
    rng = np.random.default_rng(7)
    base = bytearray(build(events(400), per_packet=100, other_streams=True))
    path = tmp_path / "fuzz.aedat4"
    outcomes = {"ok": 0, "error": 0}
    for _ in range(150):
        data = base.copy()
        for i in rng.integers(len(MAGIC), len(data), rng.integers(1, 6)):
            data[i] = rng.integers(256)
        if rng.random() < 0.3:
            data = data[: rng.integers(len(data))]
        path.write_bytes(bytes(data))
        try:
            read(path, 128)
            outcomes["ok"] += 1
        except EventFileError:
            outcomes["error"] += 1
    assert outcomes["error"] > 0 and outcomes["ok"] > 0


def test_open_events_dispatches_here():
    from ultrafine.drivers.eventfiles import open_events

    with open_events(need(DVX)) as r:
        assert (r.format, r.width, r.height) == ("AEDAT4", 320, 240)
        assert sum(len(c) for c in r) == DVX_COUNT
