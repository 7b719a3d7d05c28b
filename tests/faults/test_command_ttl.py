"""Fault row 13: every StageCommand has a time-to-live (``ttl_ms``, set by the PID's
``command_ttl_ms``). A stage drops a command that arrives already dead and counts it;
when the last command it took runs out with no newer one (the controller is dead, hung
or cut off) it holds: the target's ramp stops where it had got to and HOLD is set, at
exactly ``t_us + ttl_ms``; a fresh command is obeyed at once. Virtual time, exact."""

from __future__ import annotations

import math
import time

import pytest

from ultrafine.blocks.control.pid import PointingPid
from ultrafine.blocks.messages.perception import FilterState
from ultrafine.blocks.messages.stage import StageCommand
from ultrafine.blocks.stage.can_stage import CanStage
from ultrafine.blocks.stage.command_ttl import CommandTtl, expiry_us
from ultrafine.blocks.stage.simulated_stage import SimulatedStage
from ultrafine.drivers.stage_models import STATUS_HOLD
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.params import ParamError

STAGE = {"model": "flexure", "latency_ms": 0.0, "hysteresis_um": 0.0}
PID = {"kp": 0.5, "command_hz": 100.0, "command_ttl_ms": 50.0}


def cmd(t_us, x, seq, ttl_ms, vx=0.0):
    return StageCommand(t_us=t_us, x_um=x, y_um=0.0, seq=seq, vx_um_s=vx, ttl_ms=ttl_ms)


def held(state) -> bool:
    return bool(state.status & STATUS_HOLD)


def closed_loop(pid, stage, from_us, until_us, controller_alive=True):
    """1 ms steps: an estimate every 100 ms (2 px off, drifting 2 px/s) and the PID's
    resends while the controller is alive; its commands reach the stage at once."""
    for t_us in range(from_us, until_us, 1_000):
        n = len(pid.outputs["command"])
        if controller_alive:
            if t_us % 100_000 == 0:
                est = FilterState(t_us=t_us, valid=True, x_px=2.0, y_px=0.0, vx_px_s=2.0)
                pid.feed("estimate", est, at_us=t_us)
            pid.run_timers(until_us=t_us + 1)
        stage.run_timers(until_us=t_us)
        for c in pid.outputs["command"][n:]:
            stage.feed("command", c, at_us=t_us)
        stage.run_timers(until_us=t_us + 1)


def test_an_expired_command_is_dropped_and_counted():
    h = BlockHarness(SimulatedStage, STAGE)
    h.feed("command", cmd(0, 5.0, 1, ttl_ms=100.0))
    h.run_timers(until_us=50_000)
    h.feed("command", cmd(50_000, -5.0, 2, ttl_ms=100.0), at_us=150_000)  # dead on arrival
    h.feed("command", cmd(50_001, 3.0, 3, ttl_ms=100.0), at_us=150_000)  # 1 us to live
    assert list(h.block._pending[-1][1:3]) == [3.0, 0.0]  # taken, the dead one not
    assert h.block.ttl.expired == 1 and h.metrics["block_expired_commands"] == 1
    h.feed("command", cmd(60_000, 4.0, 4, ttl_ms=0.0), at_us=10_000_000)  # 0: no expiry
    assert h.block.ttl.expired == 1 and h.block.ttl.expires_us is None
    h.stop()
    assert "block_commands_out_of_order" not in h.metrics  # counted as expired only


def test_after_the_controller_goes_silent_the_stage_holds_within_its_ttl():
    stepper = {"model": "stepper", "latency_ms": 0.0, "missed_step_prob": 0.0}
    pid, stage = BlockHarness(PointingPid, PID), BlockHarness(SimulatedStage, stepper)
    closed_loop(pid, stage, 0, 500_000)  # the controller dies at 500 ms
    last = pid.outputs["command"][-1]
    assert last.t_us == 490_000 and last.ttl_ms == 50.0  # its last resend
    assert last.vx_um_s == pytest.approx(2.0 * 4.86)  # a ramp the stage was following
    closed_loop(pid, stage, 500_000, 800_000, controller_alive=False)
    states = stage.outputs["state"]
    first_hold = next(s.t_us for s in states if held(s))
    assert first_hold == last.t_us + 50_000  # exactly the TTL after the last command
    assert not any(held(s) for s in states if s.t_us < first_hold)
    assert all(held(s) for s in states if s.t_us >= first_hold)
    # the target stopped where the ramp had got to at the expiry, not going on with it
    frozen = last.x_um + last.vx_um_s * 0.050
    assert stage.block.stage.target[0] == pytest.approx(frozen, abs=1e-9)
    quiet = [s.x_um for s in states if s.t_us >= first_hold + 10_000]
    assert max(quiet) == min(quiet)  # not a step more (the ramp would go on 2.4 um)
    assert quiet[-1] == pytest.approx(frozen, abs=0.05)  # within a 50 nm step of it
    stage.stop()
    assert stage.metrics["block_command_ttl_holds"] == 1


def test_a_fresh_command_resumes_control_at_once():
    pid, stage = BlockHarness(PointingPid, PID), BlockHarness(SimulatedStage, STAGE)
    closed_loop(pid, stage, 0, 500_000)
    closed_loop(pid, stage, 500_000, 800_000, controller_alive=False)
    assert held(stage.outputs["state"][-1])
    closed_loop(pid, stage, 800_000, 820_000)  # the controller is back at 800 ms
    fresh = next(c for c in pid.outputs["command"] if c.t_us == 800_000)
    at = {s.t_us: s for s in stage.outputs["state"]}
    assert not held(at[800_000])  # the tick it arrived on
    assert stage.block.stage.target[0] == pytest.approx(fresh.x_um + fresh.vx_um_s * 0.019)


def test_the_pid_sets_the_ttl_well_beyond_its_resend_period():
    h = BlockHarness(PointingPid, {"kp": 0.5})
    h.feed("estimate", FilterState(t_us=0, valid=True, x_px=1.0, y_px=0.0))
    assert h.outputs["command"][-1].ttl_ms == 1000.0  # the default: 10 loop periods at 10 Hz
    with pytest.raises(ParamError, match="two resend periods"):
        BlockHarness(PointingPid, {"command_hz": 100.0, "command_ttl_ms": 20.0})
    with pytest.raises(ParamError, match="must exceed coast_ms"):
        BlockHarness(PointingPid, {"coast_ms": 500.0, "command_ttl_ms": 400.0})
    BlockHarness(PointingPid, {"coast_ms": 500.0, "command_ttl_ms": 0.0})  # 0: no expiry


def test_the_ttl_rule_on_its_own():
    assert expiry_us(cmd(100, 0.0, 1, ttl_ms=2.5)) == 2_600
    for never in (0.0, -1.0, math.nan):
        assert expiry_us(cmd(100, 0.0, 1, ttl_ms=never)) is None
    warnings, metrics = [], {}
    ttl = CommandTtl("s", warnings.append, metrics.__setitem__)
    assert not ttl.runs_out(10**9)  # nothing taken: nothing to hold
    ttl.taken(cmd(1_000, 0.0, 1, ttl_ms=1.0))
    assert not ttl.runs_out(1_999) and ttl.runs_out(2_000) and not ttl.runs_out(3_000)
    assert ttl.status(1) == 1 | STATUS_HOLD and ttl.holds == 1
    assert ttl.arrived(cmd(5_000, 0.0, 2, ttl_ms=1.0), 5_999)
    assert not ttl.arrived(cmd(5_000, 0.0, 2, ttl_ms=1.0), 6_000)
    ttl.taken(cmd(5_000, 0.0, 2, ttl_ms=1.0))
    assert ttl.status(1) == 1 and metrics == {"s_expired_commands": 1}
    assert len(warnings) == 2  # the first expired command, the first hold


def test_the_can_stage_drops_an_expired_command_and_holds_where_it_is():
    params = {
        "simulate_drive": True,
        "channel": "ultrafine-faults-ttl",
        "mode": "flexure",
        "heartbeat_ms": 20,
        "heartbeat_lost_ms": 120,
        "max_speed_um_s": 20.0,  # 6 um take 300 ms: the hold comes mid-way
    }
    h = BlockHarness(CanStage, params)
    try:
        h.feed("command", cmd(0, 6.0, 1, ttl_ms=100.0))
        h.feed("command", cmd(0, -6.0, 2, ttl_ms=100.0), at_us=100_000)  # dead on arrival
        assert list(h.block.driver.guard.goal_um) == [6.0, 0.0]
        assert h.metrics["block_expired_commands"] == 1
        h.tick("publish", at_us=100_000)  # the TTL of the one taken has run out
        assert held(h.outputs["state"][-1])
        goal = h.block.driver.guard.goal_um[0]
        assert 0.0 <= goal < 6.0  # held where the set-point was, not going on to 6
        time.sleep(0.1)
        assert h.block.driver.snapshot().setpoint_x_um == pytest.approx(goal)
        h.feed("command", cmd(200_000, 3.0, 3, ttl_ms=100.0))  # a fresh one: taken
        assert list(h.block.driver.guard.goal_um) == [3.0, 0.0] and not h.block.ttl.holding
    finally:
        h.stop()
