"""EVT 3.0 writer: round trips through the decoder, exact times across 2**24 us loops."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.messages.events import EVENT_DTYPE
from ultrafine.drivers.eventfiles import open_events
from ultrafine.drivers.eventfiles.evt3 import Evt3Decoder
from ultrafine.drivers.eventfiles.evt3_writer import Evt3Writer
from ultrafine.drivers.eventfiles.raw_header import read_raw_header
from ultrafine.drivers.eventfiles.reader import read_all

LOOP_US = 1 << 24


def synthetic(n: int, seed: int, t0: int = 0, mean_dt_us: float = 3.0, w=1280, h=720):
    """Events with bursts along rows (vector material), repeated times and random pixels."""
    rng = np.random.default_rng(seed)
    ev = np.zeros(n, dtype=EVENT_DTYPE)
    ev["t"] = t0 + np.cumsum(rng.poisson(mean_dt_us, n))
    ev["y"] = rng.integers(0, h, n)
    ev["x"] = rng.integers(0, w, n)
    ev["p"] = rng.integers(0, 2, n)
    # Bursts: runs of events at one time and row with rising x, as sensors produce.
    starts = np.flatnonzero(rng.random(n) < 0.05)
    for s in starts[:-1]:
        k = min(int(rng.integers(3, 30)), n - s)
        x0 = int(rng.integers(0, w - 40))
        xs = np.sort(rng.choice(np.arange(x0, x0 + 40), k, replace=False))
        ev["t"][s : s + k] = ev["t"][s]
        ev["y"][s : s + k] = ev["y"][s]
        ev["p"][s : s + k] = ev["p"][s]
        ev["x"][s : s + k] = xs
    ev["t"] = np.maximum.accumulate(ev["t"])
    return ev


def write(path, batches, w=1280, h=720):
    with Evt3Writer(path, w, h) as wr:
        for b in batches:
            wr.write(b)
    return path


def test_round_trip_exact_and_uses_vectors(tmp_path):
    ev = synthetic(50_000, 1)
    p = write(tmp_path / "a.raw", [ev])
    back = read_all(p)
    assert np.array_equal(back, ev)
    words = np.frombuffer(p.read_bytes()[read_raw_header(open(p, "rb")).size :], "<u2")
    types = set((words >> 12).tolist())
    assert {0x0, 0x2, 0x3, 0x4, 0x5, 0x6, 0x8} <= types
    assert len(words) < 2 * len(ev)  # vectors and shared times make it compact


def test_header_is_prophesee_style(tmp_path):
    p = write(tmp_path / "h.raw", [synthetic(10, 2, w=640, h=480)], 640, 480)
    text = p.read_bytes().split(b"% end\n")[0].decode()
    assert "% evt 3.0\n" in text and "% format EVT3;height=480;width=640\n" in text
    assert "% geometry 640x480\n" in text
    with open_events(p) as r:
        assert (r.format, r.width, r.height) == ("EVT3", 640, 480)


@pytest.mark.parametrize("t0", [0, LOOP_US - 5, 5 * LOOP_US + 123, 300 * LOOP_US])
def test_long_stream_across_loops(tmp_path, t0):
    # ~60 s of sparse events (several 16.7 s loops), a gap of two whole loops, then a burst.
    a = synthetic(4_000, 3, t0=t0, mean_dt_us=15_000)
    gap = synthetic(500, 4, t0=int(a["t"][-1]) + 2 * LOOP_US + 17, mean_dt_us=1)
    ev = np.concatenate([a, gap])
    assert ev["t"][-1] - ev["t"][0] > 3 * LOOP_US
    p = write(tmp_path / "long.raw", np.array_split(ev, 7))
    for chunk in (3, 4097, 1 << 20):  # odd sizes cut words and vector runs
        assert np.array_equal(read_all(p, chunk_bytes=chunk), ev), chunk


def test_exact_loop_boundaries(tmp_path):
    ts = [0, 4095, 4096, LOOP_US - 1, LOOP_US, LOOP_US + 1, 2 * LOOP_US - 4096, 2 * LOOP_US,
          7 * LOOP_US, 7 * LOOP_US + 4095, 9 * LOOP_US + 4096]  # fmt: skip
    ev = np.zeros(len(ts), dtype=EVENT_DTYPE)
    ev["t"] = ts
    ev["x"] = np.arange(len(ts))
    p = write(tmp_path / "b.raw", [ev[:1], ev[1:4], ev[4:]])
    assert read_all(p)["t"].tolist() == ts
    assert np.array_equal(read_all(p, chunk_bytes=5), ev)


def test_decoder_fed_any_chunking(tmp_path):
    ev = synthetic(5_000, 5, t0=LOOP_US - 3_000, mean_dt_us=10)
    p = write(tmp_path / "c.raw", [ev[:1234], ev[1234:1235], ev[1235:]])
    data = p.read_bytes()
    start = read_raw_header(open(p, "rb")).size
    rng = np.random.default_rng(0)
    cuts = np.sort(rng.integers(start, len(data), 40))
    d = Evt3Decoder(p, start)
    parts = [d.decode(data[a:b]) for a, b in zip([start, *cuts], [*cuts, len(data)], strict=True)]
    d.finish()
    assert np.array_equal(np.concatenate(parts), ev)


def test_vectors_spanning_windows_and_edges(tmp_path):
    # One long run across many 12-pixel windows, to the sensor's last column.
    xs = np.r_[0:40, 41, 44, 1240:1280]
    ev = np.zeros(len(xs), dtype=EVENT_DTYPE)
    ev["x"], ev["y"], ev["p"], ev["t"] = xs, 719, 1, 10
    p = write(tmp_path / "v.raw", [ev])
    assert np.array_equal(read_all(p), ev)


@pytest.mark.parametrize(
    "bad, match",
    [
        (dict(t=[5, 4]), "not sorted"),
        (dict(t=[-1, 0]), "negative"),
        (dict(x=[1280, 0]), "outside"),
        (dict(y=[0, 720]), "outside"),
        (dict(p=[2, 0]), "polarity"),
    ],
)
def test_bad_events_are_clear_errors(tmp_path, bad, match):
    ev = np.zeros(2, dtype=EVENT_DTYPE)
    for k, v in bad.items():
        ev[k] = v
    with Evt3Writer(tmp_path / "bad.raw", 1280, 720) as w, pytest.raises(ValueError, match=match):
        w.write(ev)


def test_time_going_back_across_batches(tmp_path):
    ev = np.zeros(1, dtype=EVENT_DTYPE)
    ev["t"] = 100
    with Evt3Writer(tmp_path / "d.raw", 64, 64) as w:
        w.write(ev)
        ev["t"] = 99
        with pytest.raises(ValueError, match="before the last written"):
            w.write(ev)
    with pytest.raises(ValueError, match="2048"):
        Evt3Writer(tmp_path / "e.raw", 4096, 64)
