"""Fault row 13: duplicated or reordered StageCommands. Targets are absolute, so a
duplicate is harmless; a command older than the last one taken (``t_us``, then ``seq``)
is dropped and counted, so a reordering link cannot send the stage back to a stale
target; a restarted controller (``seq`` from 1 again, newer ``t_us``) is obeyed."""

from __future__ import annotations

import time

import pytest

from ultrafine.blocks.messages.stage import CommandOrder, StageCommand
from ultrafine.blocks.stage.can_stage import CanStage
from ultrafine.blocks.stage.simulated_stage import SimulatedStage
from ultrafine.runtime.execution.harness import BlockHarness

STAGE = {"model": "flexure", "latency_ms": 0.0, "hysteresis_um": 0.0}


def cmd(t_us, x, seq):
    return StageCommand(t_us=t_us, x_um=x, y_um=0.0, seq=seq)


def settle(h, until_us):
    h.run_timers(until_us=until_us)
    return h.outputs["state"][-1].x_um


def test_a_duplicated_command_moves_the_stage_no_further():
    once, twice = BlockHarness(SimulatedStage, STAGE), BlockHarness(SimulatedStage, STAGE)
    once.feed("command", cmd(0, 5.0, 1))
    for _ in range(2):
        twice.feed("command", cmd(0, 5.0, 1))
    twice.run_timers(until_us=10_000)
    twice.feed("command", cmd(0, 5.0, 1), at_us=10_000)  # a late replay of the same
    assert settle(twice, 50_000) == pytest.approx(settle(once, 50_000))
    assert settle(twice, 50_000) == pytest.approx(5.0, abs=0.05)


def test_an_older_command_arriving_late_is_dropped_and_counted():
    clean, h = BlockHarness(SimulatedStage, STAGE), BlockHarness(SimulatedStage, STAGE)
    for stage in (clean, h):
        stage.feed("command", cmd(0, 2.0, 1))
        stage.feed("command", cmd(10_000, 6.0, 2), at_us=10_000)
        stage.run_timers(until_us=20_000)
    h.feed("command", cmd(0, 2.0, 1), at_us=20_000)  # reordered: seq 1 after seq 2
    h.feed("command", cmd(10_000, -3.0, 1), at_us=20_000)  # same time, lower seq
    path = [settle(h, t_us) for t_us in range(21_000, 60_000, 1_000)]
    assert path == [settle(clean, t_us) for t_us in range(21_000, 60_000, 1_000)]
    assert path[-1] == pytest.approx(6.0, abs=0.1)  # never went back
    h.stop()
    assert h.metrics["block_commands_out_of_order"] == 2


def test_a_restarted_controller_is_obeyed_at_once():
    h = BlockHarness(SimulatedStage, STAGE)
    for seq in range(1, 50):
        h.feed("command", cmd(seq * 1_000, 4.0, seq))
    h.feed("command", cmd(60_000, -4.0, 1), at_us=60_000)  # seq starts again, newer time
    assert settle(h, 61_000) < 4.0  # moving back from the next model step on (1 ms)
    assert settle(h, 100_000) == pytest.approx(-4.0, abs=0.05)
    h.stop()
    assert "block_commands_out_of_order" not in h.metrics


def test_the_order_rule_on_its_own():
    order = CommandOrder()
    assert order.take(cmd(100, 0.0, 0)) and order.take(cmd(100, 0.0, 0))  # seq 0: unnumbered
    assert order.take(cmd(100, 0.0, 5)) and not order.take(cmd(100, 0.0, 4))
    assert not order.take(cmd(99, 0.0, 6)) and order.take(cmd(101, 0.0, 1))
    assert order.dropped == 2


def test_the_can_stage_drops_an_older_command_before_the_drive_sees_it():
    params = {
        "simulate_drive": True,
        "channel": "ultrafine-faults-order",
        "mode": "flexure",
        "heartbeat_ms": 20,
        "heartbeat_lost_ms": 120,
    }
    h = BlockHarness(CanStage, params)
    try:
        h.feed("command", cmd(20_000, 6.0, 2))
        h.feed("command", cmd(10_000, -6.0, 1), at_us=20_000)  # reordered on the link
        time.sleep(0.05)
        assert list(h.block.driver.guard.goal_um) == [6.0, 0.0]
        assert h.metrics["stage_commands_out_of_order"] == 1
    finally:
        h.stop()
