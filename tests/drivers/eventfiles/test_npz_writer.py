"""npz writer and the suffix-chosen write_events."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.messages.events import EVENT_DTYPE
from ultrafine.drivers.eventfiles.npz_writer import NpzWriter
from ultrafine.drivers.eventfiles.reader import read_all
from ultrafine.drivers.eventfiles.writers import open_writer, write_events


def events(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ev = np.zeros(n, dtype=EVENT_DTYPE)
    ev["x"], ev["y"] = rng.integers(0, 640, n), rng.integers(0, 480, n)
    ev["p"], ev["t"] = rng.integers(0, 2, n), np.cumsum(rng.integers(0, 9, n))
    return ev


@pytest.mark.parametrize("compress", [False, True])
def test_npz_streams_and_np_load_reads_it(tmp_path, compress):
    ev = events(10_000)
    p = tmp_path / "e.npz"
    with NpzWriter(p, 640, 480, compress=compress) as w:
        for part in np.array_split(ev, 5):
            w.write(part)
        assert not p.exists()
    with np.load(p, allow_pickle=False) as z:
        assert sorted(z.files) == ["height", "p", "t", "width", "x", "y"]
        assert (int(z["width"]), int(z["height"])) == (640, 480)
        for k in "xypt":
            assert z[k].dtype == EVENT_DTYPE[k] and np.array_equal(z[k], ev[k])
    assert [q.name for q in tmp_path.iterdir()] == ["e.npz"]  # no parts left


def test_npz_abort_on_error_leaves_nothing(tmp_path):
    p = tmp_path / "x.npz"
    with pytest.raises(ValueError), NpzWriter(p, 10, 10) as w:
        w.write(events(10))  # x beyond 10
    assert list(tmp_path.iterdir()) == []


def test_write_events_by_suffix(tmp_path):
    ev = events(3_000, 1)
    for name in ("a.raw", "a.npz"):
        write_events(tmp_path / name, ev, 640, 480)
    assert np.array_equal(read_all(tmp_path / "a.raw"), ev)
    with np.load(tmp_path / "a.npz") as z:
        assert np.array_equal(z["t"], ev["t"])
    with pytest.raises(ValueError, match="cannot write '.csv'"):
        open_writer(tmp_path / "a.csv", 640, 480)
    assert not (tmp_path / "a.csv").exists()


def test_empty_file_round_trip(tmp_path):
    write_events(tmp_path / "z.npz", np.zeros(0, EVENT_DTYPE), 4, 4)
    with np.load(tmp_path / "z.npz") as z:
        assert len(z["t"]) == 0
    write_events(tmp_path / "z.raw", np.zeros(0, EVENT_DTYPE), 4, 4)
    assert len(read_all(tmp_path / "z.raw")) == 0
