"""Fault row 6: missed steps and step-size drift on a stepping stage without an encoder.
The stage's steps are 20 % short (``step_gain`` 0.8) and it reports the steps it counted;
the image, seen by the tracker, shows where it really went. ``StepGainEstimator``
compares the two and re-estimates the gain within bounds; the PID divides its
corrections by it, so the loop cancels an image jump in one step again. Virtual time:
the stage, the estimator and the PID are the real blocks; the sky is a static field
that jumps (small re-pointings) and drifts slowly; the tracker is its exact image."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.control.pid import PointingPid
from ultrafine.blocks.control.step_gain import StepGainEstimator
from ultrafine.blocks.messages.perception import FilterState, TranslationEstimate
from ultrafine.blocks.stage.simulated_stage import SimulatedStage
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.params import ParamError

PITCH = 4.86
STAGE = {"model": "stepper", "encoder": False, "step_gain": 0.8, "missed_step_prob": 0.0,
         "latency_ms": 0.0, "max_step_hz": 20_000.0}  # fmt: skip
LOOP_US = 100_000


def sky_px(t_us: int) -> np.ndarray:
    """A slow drift, and a jump of (6, -4) px every 2 s, alternating in sign."""
    k = t_us // 2_000_000
    sign = 1.0 if k % 2 else -1.0
    return np.array([0.5, -0.3]) * t_us / 1e6 + (np.array([6.0, -4.0]) * sign if k else 0.0)


def run(seconds: float, with_estimator: bool):
    stage = BlockHarness(SimulatedStage, STAGE)
    truth = stage.outputs["truth"]  # connected: the true position is published
    est = BlockHarness(StepGainEstimator, {"pitch_um": PITCH})
    pid = BlockHarness(PointingPid, {"kp": 1.0, "velocity_feedforward": 0.0, "pitch_um": PITCH})
    errors, seen = [], 0
    for k in range(1, int(seconds * 1e6 / LOOP_US) + 1):
        t = k * LOOP_US
        stage.run_timers(until_us=t + 1)
        for st in stage.outputs["state"][seen:]:
            est.feed("stage", st)
            pid.feed("stage", st)
        seen = len(stage.outputs["state"])
        actual = np.array([truth[-1].x_um, truth[-1].y_um])
        img = sky_px(t) - actual / PITCH + np.random.default_rng(k).normal(0, 0.01, 2)
        errors.append((t, *img))
        est.feed("estimate", TranslationEstimate(t_us=t, valid=True, x_px=img[0], y_px=img[1]))
        if with_estimator and est.outputs["gain"]:
            pid.feed("step_gain", est.outputs["gain"][-1], at_us=t)
        pid.feed("estimate", FilterState(t_us=t, valid=True, x_px=img[0], y_px=img[1]))
        for cmd in pid.outputs["command"][-1:]:
            stage.feed("command", cmd, at_us=t + 1)
    return est, np.array(errors)


def after_jump(errors: np.ndarray, jump_s: float) -> float:
    """The image error one loop step after the jump at ``jump_s``, over the jump's size."""
    i = int(np.searchsorted(errors[:, 0], jump_s * 1e6))
    return float(np.hypot(*errors[i + 1, 1:]) / np.hypot(*errors[i, 1:]))


@pytest.fixture(scope="module")
def runs():
    return run(20.0, True), run(20.0, False)


def test_the_step_gain_is_detected_and_estimated_within_tolerance(runs):
    (est, _), _ = runs
    g = est.outputs["gain"]
    assert g and g[-1].detected and not g[-1].out_of_bounds
    assert abs(g[-1].gain_x - 0.8) < 0.03 and abs(g[-1].gain_y - 0.8) < 0.03
    first = next(m for m in g if abs(m.gain_x - 0.8) < 0.03 and abs(m.gain_y - 0.8) < 0.03)
    assert first.t_us <= 8_000_000  # within four jumps (8 s)
    assert est.metrics["block_gain_x"] == pytest.approx(g[-1].gain_x)
    assert est.block.detections == 1 and "missed steps" in est.context.warnings[0]


def test_the_loop_recovers_a_jump_in_one_step_again(runs):
    (_, errors), (_, uncorrected) = runs
    # without the estimate 20 % of each jump is left after a step; with it, little
    assert after_jump(uncorrected, 18.0) > 0.15
    assert after_jump(errors, 18.0) < 0.06
    assert np.abs(errors[-6:-1, 1:]).max() < 0.3  # settled before the next jump (at 20 s)


def test_bounds_must_hold_one():
    with pytest.raises(ParamError, match="min_gain < 1 < max_gain"):
        BlockHarness(StepGainEstimator, {"min_gain": 1.1, "max_gain": 1.5})
