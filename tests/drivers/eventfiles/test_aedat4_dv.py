"""The AEDAT 4 reader event for event against iniVation's own dv-processing (skipped
without it), on the recorded DVXplorer file and on files this project's builder writes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from event_fixtures import EVENTS, need

from ultrafine.drivers.eventfiles.aedat4 import open_aedat4

dv = pytest.importorskip("dv_processing")
pytest.importorskip("lz4")
from aedat4_build import build  # noqa: E402
from aedat4_build import random_events as events  # noqa: E402

DVX = EVENTS / "dvxplorer_sample.aedat4"


def dv_events(path: Path) -> tuple[np.ndarray, tuple[int, int]]:
    rec = dv.io.MonoCameraRecording(str(path))
    parts = []
    while rec.isRunning():
        batch = rec.getNextEventBatch()
        if batch is not None:
            parts.append(batch.numpy())
    return np.concatenate(parts), tuple(rec.getEventResolution())


def assert_same(path: Path) -> int:
    ref, size = dv_events(path)
    with open_aedat4(path, 3000) as r:
        assert (r.width, r.height) == size
        ours = np.concatenate(list(r))
    assert len(ours) == len(ref)
    for mine, theirs in [("t", "timestamp"), ("x", "x"), ("y", "y"), ("p", "polarity")]:
        assert np.array_equal(ours[mine], ref[theirs]), mine
    return len(ours)


def test_dvxplorer_recording_matches_dv_processing():
    assert assert_same(need(DVX)) == 111_954


@pytest.mark.parametrize("compression", ["none", "LZ4", "ZSTD"])
def test_built_files_read_the_same_in_dv_processing(tmp_path, compression):
    pytest.importorskip("zstandard")
    path = tmp_path / f"{compression}.aedat4"
    path.write_bytes(build(events(2500, 640, 480, seed=3), width=640, height=480,
                           compression=compression, per_packet=600))  # fmt: skip
    assert assert_same(path) == 2500
