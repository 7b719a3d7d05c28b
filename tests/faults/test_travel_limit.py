"""Fault row 4: a stage that sits at its travel limit longer than ``limit_hold_ms`` is held
there and reported (HOLD status, a warning naming the axis, a metric) instead of being
pushed on; a target back inside the travel releases it. Virtual time, exact."""

from __future__ import annotations

from ultrafine.blocks.messages.stage import StageCommand
from ultrafine.blocks.stage.simulated_stage import SimulatedStage
from ultrafine.drivers.stage_models import (
    STATUS_HOLD,
    STATUS_LIMIT_X,
    STATUS_LIMIT_Y,
    STATUS_MOVING,
    STATUS_RECENTRE,
)
from ultrafine.runtime.execution.harness import BlockHarness

# a 50 nm x 2000 steps/s stepper: 100 um/s, so the 5 um travel is reached in ~50 ms
STAGE = {
    "model": "stepper",
    "travel_um": 5.0,
    "missed_step_prob": 0.0,
    "latency_ms": 0.0,
    "limit_hold_ms": 200.0,
}


def first(states, pred):
    return next(s.t_us for s in states if pred(s))


def test_an_axis_held_at_its_limit_is_held_and_reported_then_released():
    h = BlockHarness(SimulatedStage, STAGE)
    h.feed("command", StageCommand(t_us=0, x_um=80.0, y_um=1.0, seq=1), at_us=0)
    h.run_timers(until_us=400_000)
    states = h.outputs["state"]
    at_limit_us = first(states, lambda s: s.status & STATUS_LIMIT_X)
    held_us = first(states, lambda s: s.status & STATUS_HOLD)
    assert 40_000 <= at_limit_us <= 60_000
    assert held_us - at_limit_us == 200_000  # exactly the deadline, in graph time
    assert not any(s.status & STATUS_LIMIT_Y for s in states)  # y is inside: not held
    assert h.block.held == [True, False] and h.metrics[f"{h.block.name}_limit_holds"] == 1
    # the re-centre request (an attitude offload) comes with the hold, not before
    assert first(states, lambda s: s.status & STATUS_RECENTRE) == held_us
    assert h.metrics[f"{h.block.name}_recentre_requests"] == 1
    assert len(h.context.warnings) == 1 and "axis x at its travel limit" in h.context.warnings[0]
    assert states[-1].x_um == 5.0
    # pushing on does not re-trigger: one hold, one warning, however long it lasts
    h.feed("command", StageCommand(t_us=400_000, x_um=90.0, y_um=1.0, seq=2), at_us=400_000)
    h.run_timers(until_us=600_000)
    assert h.block.limit_holds == 1 and len(h.context.warnings) == 1
    assert h.outputs["state"][-1].status & STATUS_HOLD
    assert not h.outputs["state"][-1].status & STATUS_MOVING  # no longer stepping into the stop
    # recovery: a target back inside the travel leaves the limit and releases the hold
    h.feed("command", StageCommand(t_us=600_000, x_um=2.0, y_um=1.0, seq=3), at_us=600_000)
    h.run_timers(until_us=700_000)
    after = [s for s in h.outputs["state"] if s.t_us > 600_000]
    released_us = first(after, lambda s: not s.status & STATUS_HOLD)
    assert released_us - 600_000 <= 1_000  # the first tick that moves it inward (1 ms)
    assert abs(after[-1].x_um - 2.0) < 0.1 and h.block.held == [False, False]
    assert not after[-1].status & STATUS_RECENTRE


def test_a_short_touch_of_the_limit_is_not_a_hold():
    h = BlockHarness(SimulatedStage, STAGE)
    h.feed("command", StageCommand(t_us=0, x_um=-80.0, y_um=0.0, seq=1), at_us=0)
    h.run_timers(until_us=150_000)  # at the limit from ~50 ms: 100 ms, under the 200
    h.feed("command", StageCommand(t_us=150_000, x_um=0.0, y_um=0.0, seq=2), at_us=150_000)
    h.run_timers(until_us=500_000)
    assert any(s.status & STATUS_LIMIT_X for s in h.outputs["state"])  # it did touch
    assert not any(s.status & (STATUS_HOLD | STATUS_RECENTRE) for s in h.outputs["state"])
    assert h.block.limit_holds == 0 and not h.context.warnings
