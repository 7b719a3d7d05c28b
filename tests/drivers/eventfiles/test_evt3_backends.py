"""The numba EVT 3.0 backend equals the numpy one event for event, state for state and error
for error: real recordings, written streams across several 2**24 us wraps, random word streams
of every type, random chunk boundaries and garbage (skipped where numba is not installed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from event_fixtures import EVENTS as FIXTURES
from event_fixtures import need
from hypothesis import given, settings
from hypothesis import strategies as st

from ultrafine.drivers.eventfiles import EventFileError
from ultrafine.drivers.eventfiles import evt3 as evt3_module
from ultrafine.drivers.eventfiles.evt3 import Evt3Decoder
from ultrafine.drivers.eventfiles.evt3_numba import STATE
from ultrafine.drivers.eventfiles.evt3_writer import Evt3Writer
from ultrafine.drivers.eventfiles.raw_header import read_raw_header

pytest.importorskip("numba")

LOOP_US = 1 << 24
KNOWN_TYPES = [0x0, 0x2, 0x3, 0x4, 0x5, 0x6, 0x7, 0x8, 0xA, 0xE, 0xF]


def _run(backend: str, data: bytes, cuts, width=None, height=None):
    """(events, triggers, state after each chunk) or the error, decoding ``data`` in pieces."""
    d = Evt3Decoder("f.raw", 100, width, height, backend=backend)
    assert d.backend == backend
    events, triggers, states = [], [], []
    try:
        for a, b in zip([0, *cuts], [*cuts, len(data)], strict=True):
            events.append(d.decode(data[a:b]))
            triggers.append(d.triggers.copy())
            states.append(tuple(getattr(d, name) for name in STATE))
        d.finish()
    except EventFileError as exc:
        return ("error", str(exc), exc.offset, len(events))
    return np.concatenate(events), np.concatenate(triggers), states


def assert_same(data: bytes, cuts=(), width=None, height=None):
    a = _run("numpy", data, list(cuts), width, height)
    b = _run("numba", data, list(cuts), width, height)
    if isinstance(a[0], str) or isinstance(b[0], str):
        assert a == b
        return a
    assert a[0].dtype == b[0].dtype and np.array_equal(a[0], b[0])
    assert np.array_equal(a[1], b[1])
    assert a[2] == b[2]
    return a


def random_cuts(rng, size: int, k: int) -> list[int]:
    return sorted(set(rng.integers(0, size + 1, k).tolist()))


def body_of(path: Path) -> bytes:
    with open(path, "rb") as f:
        return path.read_bytes()[read_raw_header(f, path).size :]


@pytest.mark.parametrize("name", ["evt3_pedestrians_head.raw", "evt3_gen41_sample.raw"])
def test_real_recordings_whole_and_random_chunks(name):
    path = need(FIXTURES / name)
    data = body_of(path)
    ev = assert_same(data, width=1280, height=720)[0]
    assert len(ev) == {"evt3_pedestrians_head.raw": 5000, "evt3_gen41_sample.raw": 219_596}[name]
    rng = np.random.default_rng(len(data))
    for k in (3, 50):
        chunked = assert_same(data, random_cuts(rng, len(data), k), 1280, 720)[0]
        assert np.array_equal(chunked, ev)


def test_written_stream_across_several_wraps(tmp_path):
    rng = np.random.default_rng(5)
    n = 30_000
    ev = np.zeros(n, dtype=[("x", "<u2"), ("y", "<u2"), ("p", "u1"), ("t", "<i8")])
    ev["t"] = np.sort(rng.integers(0, 4 * LOOP_US + 12_345, n))
    ev["x"], ev["y"], ev["p"] = (
        rng.integers(0, 1280, n),
        rng.integers(0, 720, n),
        rng.integers(0, 2, n),
    )
    ev["x"][::7] = np.minimum(ev["x"][::7], 1270)
    ev["x"][1::7] = ev["x"][::7][: len(ev["x"][1::7])] + 1  # neighbours: vector words
    ev["y"][1::7], ev["t"][1::7] = (
        ev["y"][::7][: len(ev["y"][1::7])],
        ev["t"][::7][: len(ev["t"][1::7])],
    )
    ev = ev[np.argsort(ev["t"], kind="stable")]
    with Evt3Writer(tmp_path / "w.raw", 1280, 720) as w:
        w.write(ev)
    data = body_of(tmp_path / "w.raw")
    out = assert_same(data, width=1280, height=720)
    assert out[0]["t"][-1] > 4 * LOOP_US and out[2][-1][2] == 4  # four loops counted
    assert np.array_equal(out[0]["t"], ev["t"])
    cuts = random_cuts(np.random.default_rng(1), len(data), 200)
    assert np.array_equal(assert_same(data, cuts, 1280, 720)[0], out[0])


def random_words(rng, n: int, types=KNOWN_TYPES) -> bytes:
    """Words of the given types with random payloads, TIME_HIGH often falling back (wraps)."""
    typ = rng.choice(types, n)
    payload = rng.integers(0, 1 << 12, n)
    high = typ == 0x8
    steps = np.where(rng.random(high.sum()) < 0.01, rng.integers(0, 4096, high.sum()), 9)
    payload[high] = np.cumsum(rng.integers(0, 1 + steps)) % 4096  # some jumps, mostly +0..9
    return ((typ << 12) | payload).astype("<u2").tobytes()


@pytest.mark.parametrize("seed", range(6))
def test_random_word_streams_every_type(seed):
    rng = np.random.default_rng(seed)
    data = random_words(rng, 20_000)
    out = assert_same(data, random_cuts(rng, len(data), 30))
    assert len(out[0]) > 10_000 and len(out[1]) > 100 and out[2][-1][2] >= 1
    # Bounded geometry: the first event outside it is an error at its word, on both.
    err = assert_same(data, random_cuts(rng, len(data), 5), width=1280, height=720)
    assert isinstance(err[0], str) and "outside the header's geometry" in err[1]


def test_events_before_the_first_time_high_are_dropped_on_both():
    words = np.array([0x0005, 0x2001, 0x3010, 0x4FFF, 0xA001, 0x6123, 0x8001, 0x2002], "<u2")
    ev, tr, _ = assert_same(words.tobytes(), [4, 5, 11])
    assert ev.tolist() == [(2, 5, 0, 4096)] and len(tr) == 0


def test_unknown_word_types_are_the_same_error():
    rng = np.random.default_rng(9)
    for bad in (0x1, 0x9, 0xB, 0xC, 0xD):
        words = np.frombuffer(random_words(rng, 500), "<u2").copy()
        words[321] = (bad << 12) | 5
        err = assert_same(words.tobytes(), [100, 700])
        assert isinstance(err[0], str) and err[2] == 100 + 2 * 321 and f"0x{bad:X}" in err[1]


@settings(max_examples=150, derandomize=True, deadline=None, database=None)
@given(data=st.binary(max_size=800), cut=st.integers(0, 800), limit=st.booleans())
def test_garbage_same_on_both(data, cut, limit):
    cuts = [min(cut, len(data))]
    assert_same(data, cuts, *((64, 64) if limit else (None, None)))


def test_backend_choice(monkeypatch):
    monkeypatch.setenv("ULTRAFINE_NO_NUMBA", "1")
    assert evt3_module.default_backend() == "numpy" and Evt3Decoder().backend == "numpy"
    monkeypatch.setenv("ULTRAFINE_NO_NUMBA", "0")
    assert Evt3Decoder().backend == "numba"
    with pytest.raises(ValueError, match="backend"):
        Evt3Decoder(backend="cuda")


def test_loop_threshold_on_both():
    # TIME_HIGH falling back by 4085 steps is a wrap; by 4084 it is not.
    words = np.array([0x8FFF, 0x2001, 0x800A, 0x2001, 0x8FFE, 0x2001, 0x800A, 0x2001], "<u2")
    for cuts in ([], [6], [3, 9, 13]):
        ev = assert_same(words.tobytes(), cuts)[0]
        assert ev["t"].tolist() == [
            4095 << 12,
            LOOP_US + (10 << 12),
            LOOP_US + (4094 << 12),
            LOOP_US + (10 << 12),
        ]
