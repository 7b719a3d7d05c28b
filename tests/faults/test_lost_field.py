"""Fault row 3: fewer than 3 stars, or none (occlusion, a slew). The chain tracker ->
Kalman filter -> PID, each block real, in virtual time: the tracker goes ``lost``, the
filter's state is invalid, the stage's target holds (its ramp stops after ``coast_ms``)
and control resumes when the stars return, with a bounded recovery time."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.control.pid import PointingPid
from ultrafine.blocks.messages.perception import StarList
from ultrafine.blocks.perception.kalman import TranslationKalmanFilter
from ultrafine.blocks.perception.star_tracker import StarTracker
from ultrafine.runtime.execution.harness import BlockHarness

RNG = np.random.default_rng(3)
SKY = np.column_stack([RNG.uniform(100, 1180, 12), RNG.uniform(80, 640, 12)])
WINDOW_US = 100_000


def stars(k, shift=(0.0, 0.0), which=None):
    pos = (SKY if which is None else SKY[which]) + np.asarray(shift)
    pos = pos + RNG.normal(0, 0.02, pos.shape)
    n, t0 = len(pos), k * WINDOW_US
    return StarList(
        t_us=t0 + WINDOW_US,
        t_start_us=t0,
        t_end_us=t0 + WINDOW_US,
        x_px=pos[:, 0],
        y_px=pos[:, 1],
        weight=np.full(n, 100.0),
        n_pixels=np.full(n, 9),
        sigma_major_px=np.ones(n),
        sigma_minor_px=np.ones(n),
        t_mean_us=np.full(n, t0 + WINDOW_US / 2),
    )


class Chain:
    """Tracker, filter and PID wired by hand: each output fed to the next at once."""

    def __init__(self) -> None:
        self.tracker = BlockHarness(StarTracker, {"lost_after": 5})
        self.kf = BlockHarness(TranslationKalmanFilter)
        self.pid = BlockHarness(PointingPid, {"kp": 0.5, "coast_ms": 300.0})
        self.windows: list[tuple[int, str, bool, int]] = []  # (k, state, valid, commands)

    def window(self, k: int, s: StarList) -> None:
        at = s.t_end_us
        self.tracker.feed("stars", s, at_us=at)
        self.kf.feed("measurement", self.tracker.outputs["estimate"][-1], at_us=at)
        state = self.kf.outputs["state"][-1]
        self.pid.feed("estimate", state, at_us=at)
        self.windows.append((k, state.state, state.valid, len(self.pid.outputs["command"])))


def test_occlusion_then_no_stars_holds_the_stage_then_reacquires():
    c = Chain()
    for k in range(10):  # tracking a field drifting 0.5 px per window
        c.window(k, stars(k, (0.5 * k, 0.0)))
    before = c.pid.outputs["command"][-1]
    assert before.vx_um_s > 0  # following the drift
    for k in range(10, 16):
        c.window(k, stars(k, (0.5 * k, 0.0), which=[2, 7]))  # two stars left
    for k in range(16, 20):
        c.window(k, stars(k, which=[]))  # none: a slew
    lost = c.windows[10:20]
    assert all(not valid for _, _, valid, _ in lost)
    assert lost[-1][1] == "lost"
    held = c.pid.outputs["command"][-1]
    # one command while lost: the ramp stopped, coast_ms after the last target
    assert len(c.pid.outputs["command"]) == lost[0][3] + 1
    assert held.vx_um_s == 0.0 and held.t_us == before.t_us + 300_000
    assert held.x_um == pytest.approx(before.x_um + before.vx_um_s * 0.3)
    # the stars come back 3 px further on: control resumes within two windows
    for k in range(20, 26):
        c.window(k, stars(k, (13.0, 0.0)))
    back = c.windows[20:]
    first_valid = next(i for i, (_, _, valid, _) in enumerate(back) if valid)
    assert first_valid == 0 and back[0][1] == "tracking"  # recovery: the first window
    assert back[0][3] == lost[-1][3] + 1  # a new target in that same window
    assert c.kf.outputs["state"][-1].x_px == pytest.approx(13.0, abs=0.2)
    c.tracker.stop()
    assert c.tracker.metrics["block_reacquisitions"] == 1
