"""Fuzz the event file readers: random and mutated bytes give events or EventFileError, never
another exception or a hang. Derandomized with a small budget, so CI runs are the same."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from event_fixtures import EVENTS as FIXTURES
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ultrafine.blocks.messages.events import EVENT_DTYPE
from ultrafine.drivers.eventfiles import EventFileError
from ultrafine.drivers.eventfiles.reader import read_all
from ultrafine.drivers.eventfiles.writers import write_events

FUZZ = settings(  # tools/fuzz.py sets ULTRAFINE_FUZZ_EXAMPLES for longer, seeded runs
    max_examples=int(os.environ.get("ULTRAFINE_FUZZ_EXAMPLES", "100")),
    derandomize="ULTRAFINE_FUZZ_EXAMPLES" not in os.environ,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
HEADERS = {
    ".raw": [
        b"% evt 3.0\n% format EVT3;height=720;width=1280\n% end\n",
        b"% evt 2.0\n% geometry 640x480\n",
        b"% format EVT21;width=1280;height=720\n% end\n",
        b"% format EVT21;endianness=legacy;width=64;height=64\n% end\n",
    ],
    ".dat": [b"% Data file\n% Version 2\n\x00\x08", b"% Height 10\n% Width 10\n\x0c\x08"],
    ".npy": [b"\x93NUMPY\x01\x00"],
    ".npz": [b"PK\x03\x04"],
    ".csv": [b"x,y,p,t\n"],
}


def _small_events() -> np.ndarray:
    rng = np.random.default_rng(3)
    ev = np.zeros(300, dtype=EVENT_DTYPE)
    ev["x"], ev["y"], ev["p"] = rng.integers(0, 64, 300), rng.integers(0, 64, 300), 1
    ev["t"] = np.cumsum(rng.integers(0, 5000, 300))
    return ev


def _seeds() -> list[tuple[str, bytes]]:
    """Valid files to mutate: the small real fixtures (when present) and written ones."""
    out = []
    for name in ("evt3_pedestrians_head.raw", "ncars_obj_004397_td.dat"):
        if (FIXTURES / name).exists():
            out.append((Path(name).suffix, (FIXTURES / name).read_bytes()[:6000]))
    with tempfile.TemporaryDirectory() as d:
        for suffix in (".raw", ".npz"):
            p = Path(d) / f"w{suffix}"
            write_events(p, _small_events(), 64, 64)
            out.append((suffix, p.read_bytes()))
        np.save(Path(d) / "w.npy", _small_events())
        out.append((".npy", (Path(d) / "w.npy").read_bytes()))
    out.append((".csv", b"x,y,p,t\n" + b"".join(b"%d,%d,1,%d\n" % (i, i, i) for i in range(50))))
    return out


SEEDS = _seeds()


def _decode(data: bytes, suffix: str, chunk: int) -> None:
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / f"f{suffix}"
        p.write_bytes(data)
        try:
            ev = read_all(p, chunk_bytes=chunk)
        except EventFileError as exc:
            assert str(p) in str(exc)
            return
        assert ev.dtype == EVENT_DTYPE


@FUZZ
@given(
    suffix=st.sampled_from(sorted(HEADERS)),
    head=st.integers(0, 3),
    body=st.binary(max_size=600),
    chunk=st.sampled_from([1, 7, 64, 1 << 20]),
)
def test_random_bytes_after_a_header(suffix, head, body, chunk):
    headers = HEADERS[suffix]
    _decode(headers[head % len(headers)] + body, suffix, chunk)


@FUZZ
@given(
    seed=st.integers(0, len(SEEDS) - 1),
    edits=st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)), min_size=1, max_size=8),
    cut=st.floats(0.05, 1.0),
    chunk=st.sampled_from([5, 1000, 1 << 20]),
)
def test_mutated_valid_files(seed, edits, cut, chunk):
    suffix, data = SEEDS[seed]
    buf = bytearray(data[: max(1, int(len(data) * cut))])
    for where, value in edits:
        buf[min(len(buf) - 1, int(where * len(buf)))] = value
    _decode(bytes(buf), suffix, chunk)


@pytest.mark.parametrize("suffix", [".raw", ".dat", ".npy", ".npz", ".csv", ".hdf5", ".aedat4"])
def test_pure_garbage_every_suffix(suffix):
    rng = np.random.default_rng(7)
    for n in (0, 1, 2, 9, 1000):
        _decode(rng.integers(0, 256, n, dtype=np.uint8).tobytes(), suffix, 64)
