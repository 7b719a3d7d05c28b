"""The open-loop evaluation: alignment with the truth, metrics, trajectory.csv."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.messages.perception import TranslationEstimate
from ultrafine.blocks.messages.pointing import PointingTruth
from ultrafine.blocks.perception.open_loop_evaluation import OpenLoopEvaluation
from ultrafine.runtime.execution.harness import BlockHarness


def truth(t0, t1):
    t = np.arange(t0, t1, 1000)
    x = 2.0 * t / 1e6 + 10.0  # 2 px/s from 10 px at t = 0
    y = np.zeros_like(x, dtype=float)
    return PointingTruth(
        t_us=t1,
        times_us=t,
        x_px=x,
        y_px=y,
        nominal_x_px=x,
        nominal_y_px=y,
        stage_x_um=y,
        stage_y_um=y,
        stars_in_view=10,
    )


def test_errors_against_truth_relative_to_the_origin(tmp_path):
    h = BlockHarness(OpenLoopEvaluation, out_dir=tmp_path)
    for k in range(10):
        h.feed("truth", truth(k * 100_000, (k + 1) * 100_000))
    for k in range(1, 9):
        t = k * 100_000
        est = 2.0 * (t - 50_000) / 1e6 + (0.1 if k % 2 else -0.1)  # +-0.1 px error
        h.feed(
            "estimate",
            TranslationEstimate(
                t_us=t,
                valid=k != 4,
                x_px=est,
                y_px=0.0,
                origin_t_us=50_000,
                origin_start_us=0,
                origin_end_us=100_000,
            ),
            at_us=1_000_000,
        )
    h.stop()
    m = h.metrics
    assert m["batches"] == 8 and m["tracked_fraction"] == pytest.approx(7 / 8)
    # the origin is the truth averaged over its window [0, 100 ms): 10 + 2 * 0.0495 px,
    # 0.001 px off the truth at the origin time 50 ms, so the errors are 0.1 - 0.001 px
    # and -0.1 - 0.001 px
    errors = np.array([0.099, -0.101, 0.099, 0.099, -0.101, 0.099, -0.101])
    assert m["rmse_x_arcsec"] == pytest.approx(np.sqrt(np.mean(errors**2)) * 4.219, rel=1e-3)
    assert m["rmse_y_arcsec"] == 0.0
    assert m["max_error_arcsec"] == pytest.approx(0.101 * 4.219, rel=1e-3)
    lines = (tmp_path / "trajectory.csv").read_text().splitlines()
    assert lines[0] == "t_us,est_x_px,est_y_px,true_x_px,true_y_px" and len(lines) == 8
