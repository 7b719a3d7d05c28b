"""Prophesee RAW EVT 3.0 / 2.0 decoders against real recordings (skipped when absent)."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from event_fixtures import EVENTS as FIXTURES
from event_fixtures import need

from ultrafine.blocks.messages.events import EVENT_DTYPE
from ultrafine.drivers.eventfiles import EventFileError, open_events
from ultrafine.drivers.eventfiles.evt3 import Evt3Decoder
from ultrafine.drivers.eventfiles.raw_header import read_raw_header
from ultrafine.drivers.eventfiles.reader import read_all
from ultrafine.tools.cli import main as cli_main

PEDESTRIANS = FIXTURES / "evt3_pedestrians_head.raw"
GEN41 = FIXTURES / "evt3_gen41_sample.raw"
EVT2 = FIXTURES / "evt2_gen3_sample.raw"

FIRST_16 = [
    (707, 297, 0, 5840504), (592, 301, 0, 5840507), (997, 313, 0, 5840511),
    (150, 331, 1, 5840526), (682, 283, 1, 5840526), (595, 313, 1, 5840532),
    (14, 240, 0, 5840545), (983, 297, 0, 5840573), (599, 294, 0, 5840575),
    (983, 282, 0, 5840580), (606, 302, 0, 5840581), (689, 281, 0, 5840585),
    (689, 302, 0, 5840587), (849, 283, 1, 5840596), (542, 275, 1, 5840600),
    (649, 305, 1, 5840605),
]  # fmt: skip


def by_time(rows) -> dict:
    out: dict = {}
    for x, y, p, t in rows:
        out.setdefault(int(t), Counter())[(int(x), int(y), int(p))] += 1
    return out


def test_pedestrians_clip_matches_openeb():
    ev = read_all(need(PEDESTRIANS))
    assert ev.dtype == EVENT_DTYPE
    assert len(ev) == 5000
    assert ev["t"][0] == 5_840_504 and ev["t"][-1] == 5_885_714
    assert np.all(np.diff(ev["t"]) >= 0)
    assert by_time(ev[:16].tolist()) == by_time(FIRST_16)
    r = open_events(PEDESTRIANS)
    assert (r.format, r.width, r.height, r.header.size) == ("EVT3", 1280, 720, 166)
    r.close()


def test_gen41_sample_with_vectors():
    ev = read_all(need(GEN41))
    assert len(ev) == 219_596
    assert ev["t"].min() == 11_718_656 and ev["t"].max() == 11_727_457
    assert ev["x"].max() < 1280 and ev["y"].max() < 720


def test_evt2_sample():
    r = open_events(need(EVT2))
    assert (r.format, r.width, r.height) == ("EVT2", 640, 480)
    ev = np.concatenate(list(r))
    assert len(ev) > 100_000
    assert ev["x"].max() < 640 and ev["y"].max() < 480
    assert np.mean(np.diff(ev["t"]) >= 0) > 0.99
    assert 0 < ev["t"][-1] - ev["t"][0] < 10_000_000
    assert set(np.unique(ev["p"])) == {0, 1}


@pytest.mark.parametrize(
    "path, chunk",
    [
        (PEDESTRIANS, 7),
        (PEDESTRIANS, 1000),
        (GEN41, 101),
        (GEN41, 1000),
        (EVT2, 1000),
        (EVT2, 4093),
    ],
    ids=lambda v: v.name if isinstance(v, Path) else str(v),
)
def test_chunked_equals_whole(path, chunk):
    whole = read_all(need(path), chunk_bytes=1 << 30)
    assert np.array_equal(read_all(path, chunk_bytes=chunk), whole)


def _write(tmp_path, name, data: bytes) -> Path:
    p = tmp_path / name
    p.write_bytes(data)
    return p


@pytest.mark.parametrize("path", [PEDESTRIANS, EVT2], ids=lambda p: p.name)
def test_truncated_file_is_a_clear_error(tmp_path, path):
    data = need(path).read_bytes()
    cut = _write(tmp_path, "cut.raw", data[: len(data) - 1])
    with pytest.raises(EventFileError) as err:
        read_all(cut, chunk_bytes=1000)
    with open_events(path) as r:
        start, size = r.header.size, r._decoder.word_size
    whole_words_end = start + (len(data) - 1 - start) // size * size
    assert "cut.raw" in str(err.value) and f"byte {whole_words_end}" in str(err.value)
    assert err.value.offset == whole_words_end


def test_truncated_inside_header(tmp_path):
    p = _write(tmp_path, "h.raw", b"% evt 3.0\n% geometry 1280x7")
    with pytest.raises(EventFileError, match="header"):
        read_all(p)


def test_garbage_is_a_clear_error(tmp_path):
    rng = np.random.default_rng(1)
    junk = rng.integers(0, 256, 5000, dtype=np.uint8).tobytes()
    no_header = _write(tmp_path, "junk.raw", b"\x00" + junk)
    with pytest.raises(EventFileError, match="junk.raw"):
        read_all(no_header)
    after_header = _write(tmp_path, "junk3.raw", b"% evt 3.0\n% end\n" + junk)
    with pytest.raises(EventFileError) as err:
        read_all(after_header)
    assert "junk3.raw" in str(err.value) and "byte" in str(err.value)
    assert err.value.offset >= 16
    evt2 = _write(tmp_path, "junk2.raw", b"% evt 2.0\n" + junk)
    with pytest.raises(EventFileError, match="unknown word type"):
        read_all(evt2)


def test_unknown_format_is_a_clear_error(tmp_path):
    p = _write(tmp_path, "f.raw", b"% format EVT4;width=1280;height=720\n% end\n\x00\x00")
    with pytest.raises(EventFileError, match="EVT4"):
        open_events(p)
    with pytest.raises(EventFileError, match="n.raw"):
        open_events(_write(tmp_path, "n.raw", b"% Date today\n% end\n"))


def test_header_with_end_and_format_line(tmp_path):
    body = np.array([0x8000, 0x6005, 0x0010, 0x2803], dtype="<u2").tobytes()
    p = _write(tmp_path, "e.raw", b"% format EVT3;height=480;width=640\n% end\n" + body)
    with open(p, "rb") as f:
        head = read_raw_header(f, p)
    assert (head.format, head.width, head.height, head.size) == ("EVT3", 640, 480, 41)
    ev = read_all(p)
    assert ev.tolist() == [(3, 16, 1, 5)]


def words3(*ws) -> bytes:
    return np.array(ws, dtype="<u2").tobytes()


def test_evt3_vectors_and_time_wrap_synthetic():
    d = Evt3Decoder()
    # Before any TIME_HIGH: events are dropped.
    assert len(d.decode(words3(0x0005, 0x2001))) == 0
    data = words3(
        0x8FFF, 0x6FFE,  # t = 0xFFFFFE
        0x0007,  # y = 7
        0x3000 | 0x800 | 100,  # vector base x = 100, ON
        0x4000 | 0b100000000101,  # x = 100, 102, 111
        0x5000 | 0b10000001,  # x = 112, 119
        0xE123, 0xF456, 0x7001,  # OTHERS + CONTINUED: skipped
        0xA101,  # trigger id 1 rising
        0x8000,  # wraps: t = 2**24
        0x6003,  # t = 2**24 + 3
        0x2000 | 5,  # x = 5, OFF
    )  # fmt: skip
    ev = d.decode(data)
    t0 = 0xFFFFFE
    assert ev.tolist() == [
        (100, 7, 1, t0), (102, 7, 1, t0), (111, 7, 1, t0), (112, 7, 1, t0), (119, 7, 1, t0),
        (5, 7, 0, (1 << 24) + 3),
    ]  # fmt: skip
    assert d.triggers.tolist() == [(1, 1, t0)]
    # The vector base carries across chunks, and so does time.
    ev = d.decode(words3(0x4001))
    assert ev.tolist() == [(120, 7, 1, (1 << 24) + 3)]
    d.finish()


def test_evt3_time_low_wrap_adds_nothing():
    d = Evt3Decoder()
    ev = d.decode(words3(0x8001, 0x6FFF, 0x0001, 0x2001, 0x8002, 0x6000, 0x2002, 0x6001, 0x2003))
    assert ev["t"].tolist() == [0x1FFF, 0x2000, 0x2001]


def test_inspect_cli_json(capsys):
    assert cli_main(["inspect", str(need(GEN41)), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["format"] == "EVT3"
    assert (info["width"], info["height"]) == (1280, 720)
    assert info["events"] == 219_596
    assert (info["t_first_us"], info["t_last_us"]) == (11_718_656, 11_727_457)
    assert abs(info["on_share"] + info["off_share"] - 1) < 1e-9


def test_inspect_cli_text_and_error(capsys, tmp_path):
    assert cli_main(["inspect", str(need(PEDESTRIANS))]) == 0
    out = capsys.readouterr().out
    assert "EVT3" in out and "5,000" in out and "1280 x 720" in out
    bad = _write(tmp_path, "bad.raw", b"garbage")
    assert cli_main(["inspect", str(bad)]) == 2
    assert "bad.raw" in capsys.readouterr().err
