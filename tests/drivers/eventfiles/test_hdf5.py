"""Prophesee HDF5 reader: round trips through the writer, the ECF-codec error, bad files."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from ultrafine.blocks.messages.events import EVENT_DTYPE
from ultrafine.drivers.eventfiles.errors import EventFileError
from ultrafine.drivers.eventfiles.hdf5 import (
    ECF_FILTER_ID,
    dataset_filters,
    missing_filter_problem,
    open_hdf5,
)
from ultrafine.drivers.eventfiles.hdf5_writer import CD_DTYPE, Hdf5EventWriter, write_hdf5

h5py = pytest.importorskip("h5py")


def events(n: int, width: int = 1280, height: int = 720, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ev = np.zeros(n, EVENT_DTYPE)
    ev["x"], ev["y"] = rng.integers(0, width, n), rng.integers(0, height, n)
    ev["p"] = rng.integers(0, 2, n)
    ev["t"] = np.sort(rng.integers(0, 40_000_000, n))  # past EVT3's 16.7 s wrap, for once
    return ev


def read(path, chunk_events: int = 1 << 20) -> np.ndarray:
    parts = list(open_hdf5(path, chunk_events))
    return np.concatenate(parts) if parts else np.zeros(0, EVENT_DTYPE)


@pytest.mark.parametrize("compression", [None, "gzip"])
def test_round_trip(tmp_path, compression):
    ev = events(50_000)
    path = tmp_path / "ev.hdf5"
    assert write_hdf5(path, np.array_split(ev, 7), 1280, 720, compression) == len(ev)
    with open_hdf5(path, 6000) as r:
        assert (r.format, r.width, r.height, r.count) == ("HDF5", 1280, 720, len(ev))
        parts = list(r)
        assert len(r.triggers) == 0
    assert [len(p) for p in parts[:-1]] == [6000] * (len(parts) - 1)
    assert np.array_equal(np.concatenate(parts), ev)
    with h5py.File(path) as f:  # the layout Prophesee's tools use
        assert f["CD/events"].dtype == CD_DTYPE
        assert dataset_filters(f["CD/events"]) == ([1] if compression else [])


def test_empty_file_and_geometry_attributes(tmp_path):
    path = tmp_path / "empty.h5"
    write_hdf5(path, [], 640, 480)
    assert len(read(path)) == 0
    with h5py.File(path, "r+") as f:
        del f.attrs["geometry"]
        f.attrs["width"], f.attrs["height"] = 346, 260
    with open_hdf5(path) as r:
        assert (r.width, r.height) == (346, 260)


def test_ecf_compressed_events_name_the_plugin(tmp_path):
    path = tmp_path / "ecf.hdf5"
    with h5py.File(path, "w") as f:
        f.attrs["geometry"] = "1280x720"
        f.create_dataset(  # declares Prophesee's ECF filter, as Metavision's files do
            "CD/events", data=np.zeros(10, CD_DTYPE), chunks=(8,),
            compression=ECF_FILTER_ID, allow_unknown_filter=True,
        )  # fmt: skip
    assert not h5py.h5z.filter_avail(ECF_FILTER_ID)  # no plugin here
    with pytest.raises(EventFileError, match="ECF codec.*HDF5_PLUGIN_PATH") as err:
        open_hdf5(path)
    assert str(path) in str(err.value)


def test_filter_detection():
    avail = {1, 32001}.__contains__
    assert missing_filter_problem([1, 32001], avail) is None
    assert "ECF codec (36559)" in missing_filter_problem([1, ECF_FILTER_ID], avail)
    assert "filter 307" in missing_filter_problem([307], avail)


def test_bad_files(tmp_path):
    garbage = tmp_path / "garbage.h5"
    garbage.write_bytes(b"%not hdf5" * 100)
    with pytest.raises(EventFileError, match="not an HDF5 file") as err:
        open_hdf5(garbage)
    assert err.value.offset == 0
    with pytest.raises(EventFileError, match="no such file"):
        open_hdf5(tmp_path / "absent.hdf5")
    cases = {
        "nocd.h5": (lambda f: f.create_dataset("other", data=[1]), "no /CD/events"),
        "flat.h5": (lambda f: f.create_dataset("CD/events", data=np.zeros(3)), "fields x, y, p, t"),
        "nogeo.h5": (
            lambda f: f.create_dataset("CD/events", data=np.zeros(3, CD_DTYPE)),
            "no 'geometry'",
        ),
    }
    for name, (make, message) in cases.items():
        with h5py.File(tmp_path / name, "w") as f:
            make(f)
        with pytest.raises(EventFileError, match=message):
            open_hdf5(tmp_path / name)


def test_events_outside_the_geometry(tmp_path):
    ev = events(40_000, 640, 480)
    ev["y"][33_333] = 480
    path = tmp_path / "wrong.hdf5"
    write_hdf5(path, [ev], 640, 480)
    with pytest.raises(EventFileError, match=r"event 33333 at \(\d+, 480\) lies outside") as err:
        read(path, 10_000)
    assert err.value.offset is not None and err.value.offset > 0


def test_truncated_file(tmp_path):
    path = tmp_path / "ev.hdf5"
    with Hdf5EventWriter(path, 1280, 720) as w:
        w.write(events(100_000))
    data = path.read_bytes()
    cut = tmp_path / "cut.hdf5"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(EventFileError, match="HDF5 cannot open it .*truncated"):
        read(cut)


def test_without_h5py_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "h5py", None)  # as if h5py were not installed
    with pytest.raises(EventFileError, match=r"needs h5py: pip install 'ultrafine\[hdf5\]'"):
        open_hdf5(tmp_path / "x.hdf5")


def test_damaged_gzip_chunk_names_its_offset(tmp_path):
    path = tmp_path / "ev.hdf5"
    write_hdf5(path, [events(60_000)], 1280, 720, "gzip")
    with h5py.File(path) as f:
        info = f["CD/events"].id.get_chunk_info(2)  # events 32768..49151
    data = bytearray(path.read_bytes())
    data[info.byte_offset : info.byte_offset + 64] = b"\xff" * 64
    path.write_bytes(bytes(data))
    with pytest.raises(EventFileError, match="cannot read events 32768") as err:
        read(path, 16384)
    assert err.value.offset == info.byte_offset


def test_open_events_dispatches_here(tmp_path):
    from ultrafine.drivers.eventfiles import open_events

    ev = events(1000)
    write_hdf5(tmp_path / "a.h5", [ev], 1280, 720)
    with open_events(tmp_path / "a.h5") as r:
        assert r.format == "HDF5"
        assert np.array_equal(np.concatenate(list(r)), ev)
