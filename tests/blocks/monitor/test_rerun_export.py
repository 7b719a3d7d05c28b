"""``ultrafine view REC --rerun OUT.rrd``: a Rerun file of the error, stage and frames (the
optional extra ``rerun``; the export test skips without rerun-sdk)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import numpy as np
import pytest

from ultrafine.blocks.messages.perception import EventFrame, FilterState, StarList
from ultrafine.blocks.messages.stage import StageCommand, StageState
from ultrafine.blocks.monitor.recording_view import RecordedRun
from ultrafine.runtime.recording.writer import Recorder

CLI = [sys.executable, "-m", "ultrafine.tools.cli"]
HAVE_RERUN = importlib.util.find_spec("rerun") is not None


@pytest.fixture
def recording(tmp_path):
    path = tmp_path / "rec.mcap"
    rec = Recorder(path)
    for k in range(1, 11):
        t = k * 100_000
        x = np.array([5, 6, 7], dtype=np.uint16)
        ones = np.ones(3, np.uint32)
        frame = EventFrame(t_us=t, t_start_us=t - 100_000, t_end_us=t, x=x, y=x, count=ones,
                           on_count=ones, t_mean_us=np.zeros(3))  # fmt: skip
        stars = StarList(t_us=t, t_end_us=t, x_px=np.array([6.0]), y_px=np.array([6.0]),
                         weight=np.ones(1))  # fmt: skip
        rec.write("batcher.frame", frame, t)
        rec.write("detector.stars", stars, t)
        rec.write("kalman.state", FilterState(t_us=t, t_end_us=t, valid=True, x_px=0.1 * k), t)
        rec.write("pid.command", StageCommand(t_us=t, x_um=float(k)), t)
        rec.write("stage.state", StageState(t_us=t, x_um=float(k) - 0.5), t)
    rec.close()
    return path


def test_without_rerun_sdk_the_export_is_a_one_line_error(recording, tmp_path):
    if HAVE_RERUN:
        pytest.skip("rerun-sdk is installed here")
    result = subprocess.run(CLI + ["view", str(recording), "--rerun", str(tmp_path / "o.rrd")],
                            capture_output=True, text=True, timeout=60)  # fmt: skip
    assert result.returncode == 2
    assert result.stderr.strip() == (
        "ultrafine: --rerun needs rerun-sdk: pip install 'ultrafine[rerun]' (or rerun-sdk)"
    )


@pytest.mark.skipif(not HAVE_RERUN, reason="rerun-sdk (the optional extra 'rerun') missing")
def test_the_rrd_has_the_error_stage_and_frames(recording, tmp_path, monkeypatch):
    from ultrafine.blocks.monitor.rerun_export import export_rrd

    monkeypatch.setenv("RERUN_ANALYTICS", "false")
    out = tmp_path / "out.rrd"
    n = export_rrd(RecordedRun(recording), out)
    assert n == 40  # 10 estimates, 10 stage states, 10 commands, 10 frames
    data = out.read_bytes()
    assert data[:4] == b"RRF2"  # Rerun's file magic
    for entity in (b"error/x_arcsec", b"stage/cmd_x_um", b"frame/stars"):
        assert entity in data
