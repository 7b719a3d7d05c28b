"""The stage models and the simulated stage block."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ultrafine.blocks.messages.stage import StageCommand
from ultrafine.blocks.stage.simulated_stage import SimulatedStage
from ultrafine.drivers.stage_models import (
    STATUS_LIMIT_X,
    STATUS_MOVING,
    FlexureParams,
    FlexureStage,
    StepperParams,
    StepperStage,
)
from ultrafine.runtime.execution.harness import BlockHarness


def run(stage, seconds, dt=1e-3):
    for _ in range(int(round(seconds / dt))):
        stage.advance(dt)
    return stage


def test_stepper_moves_in_rate_limited_quantised_uneven_steps():
    p = StepperParams(step_sigma=0.0, missed_step_prob=0.0)
    s = StepperStage(p, np.random.default_rng(0))
    s.set_target(10.0, -10.0)
    run(s, 0.05)
    up = 0.05 * 2 * 1.1 / 2.1  # um per step towards +
    down = 0.05 * 2 / 2.1
    assert s.pos[0] == pytest.approx(100 * up, rel=0.02)  # 2000 steps/s for 50 ms
    assert s.pos[1] == pytest.approx(-100 * down, rel=0.02)
    assert s.status & STATUS_MOVING
    run(s, 0.5)
    assert abs(s.pos[0] - 10.0) <= up and abs(s.pos[1] + 10.0) <= down  # within a step
    assert not s.status & STATUS_MOVING


def test_stepper_misses_steps_and_stops_at_its_travel():
    s = StepperStage(StepperParams(missed_step_prob=0.2, travel_um=5.0), np.random.default_rng(1))
    s.set_target(100.0, 0.0)  # beyond the travel: clamped
    run(s, 0.02)
    assert s.pos[0] < 0.8 * 40 * 0.05 * 2 * 1.1 / 2.1  # a fifth of 40 steps did nothing
    run(s, 1.0)
    assert s.pos[0] == 5.0 and s.status & STATUS_LIMIT_X


def test_flexure_settles_in_milliseconds_then_creeps():
    s = FlexureStage(FlexureParams(hysteresis_um=0.0), np.random.default_rng(0))
    s.set_target(10.0, 0.0)
    run(s, 0.005)
    assert s.pos[0] == pytest.approx(9.9, abs=0.1)  # 1 % still to creep
    run(s, 3.0)
    assert s.pos[0] == pytest.approx(10.0, abs=0.01)


def test_flexure_hysteresis_depends_on_the_direction():
    s = FlexureStage(FlexureParams(hysteresis_um=0.5, creep_fraction=0.0), np.random.default_rng(0))
    s.set_target(5.0, 0.0)
    run(s, 0.05)
    up = s.pos[0]
    s.set_target(10.0, 0.0)
    run(s, 0.05)
    s.set_target(5.0, 0.0)
    run(s, 0.05)
    assert up == pytest.approx(4.5, abs=0.01) and s.pos[0] == pytest.approx(5.5, abs=0.01)


def test_block_applies_commands_after_the_latency_and_ignores_nan():
    h = BlockHarness(SimulatedStage, {"model": "flexure", "latency_ms": 2.0})
    h.feed("command", StageCommand(t_us=0, x_um=8.0, y_um=2.0, seq=1))
    h.feed("command", StageCommand(t_us=0, x_um=math.nan, y_um=0.0, seq=2))
    h.run_timers(until_us=20_000)
    states = {m.t_us: m for m in h.outputs["state"]}
    assert states[2_000].x_um == 0.0 and states[3_000].x_um > 0.0  # moves from 2 ms on
    assert states[19_000].x_um == pytest.approx(8.0 * 0.99, abs=0.05)


def test_a_command_with_velocity_is_followed_as_a_ramp():
    h = BlockHarness(SimulatedStage, {"model": "flexure", "latency_ms": 0.0})
    h.feed("command", StageCommand(t_us=0, x_um=1.0, y_um=0.0, seq=1, vx_um_s=100.0))
    h.run_timers(until_us=200_000)
    last = h.outputs["state"][-1]
    assert last.x_um == pytest.approx(1.0 + 100.0 * 0.199, abs=0.5)  # still moving on


def test_a_flexure_reports_its_velocity_and_a_stepper_none():
    # the camera moves the image on at the reported velocity between reports: a flexure's
    # must be its motion, a stepper's (instant steps) zero
    h = BlockHarness(SimulatedStage, {"model": "flexure", "latency_ms": 0.0})
    h.feed("command", StageCommand(t_us=0, x_um=0.0, y_um=0.0, seq=1, vx_um_s=200.0, vy_um_s=-50.0))
    h.run_timers(until_us=100_000)
    a, b = h.outputs["state"][-2:]
    rate = np.array([b.x_um - a.x_um, b.y_um - a.y_um]) / ((b.t_us - a.t_us) / 1e6)
    assert rate == pytest.approx([200.0, -50.0], rel=0.02)
    assert [b.vx_um_s, b.vy_um_s] == pytest.approx(rate, rel=0.02)
    s = BlockHarness(SimulatedStage, {"model": "stepper", "latency_ms": 0.0})
    s.feed("command", StageCommand(t_us=0, x_um=0.0, y_um=0.0, seq=1, vx_um_s=50.0))
    s.run_timers(until_us=100_000)
    last = s.outputs["state"][-1]
    assert last.x_um > 3.0 and last.vx_um_s == 0.0 and last.vy_um_s == 0.0
