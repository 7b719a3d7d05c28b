"""The CanStage block through BlockHarness, with the simulated drive on a virtual bus."""

from __future__ import annotations

import time

import pytest

from ultrafine.blocks.messages.stage import StageCommand
from ultrafine.blocks.stage.can_stage import CanStage
from ultrafine.blocks.stage.models import STATUS_FAULT
from ultrafine.drivers import StageBusError
from ultrafine.runtime.harness import BlockHarness

PARAMS = {
    "simulate_drive": True,
    "channel": "ultrafine-block-test",
    "mode": "flexure",
    "heartbeat_ms": 20,
    "heartbeat_lost_ms": 120,
    "rate_hz": 100.0,
}


def test_can_stage_moves_to_a_target():
    h = BlockHarness(CanStage, PARAMS)
    try:
        deadline = time.monotonic() + 3.0
        t_us, seq = 0, 0
        while time.monotonic() < deadline:
            seq += 1
            h.feed("command", StageCommand(t_us=t_us, x_um=6.0, y_um=-4.0, seq=seq))
            h.tick(at_us=t_us)
            last = h.outputs["state"][-1]
            if abs(last.x_um - 6.0) < 0.3 and abs(last.y_um + 4.0) < 0.3:
                break
            time.sleep(0.01)
            t_us += 10_000
        assert abs(last.x_um - 6.0) < 0.3 and abs(last.y_um + 4.0) < 0.3
        assert not last.status & STATUS_FAULT
    finally:
        h.stop()


def test_can_stage_reports_a_bus_it_cannot_open():
    with pytest.raises(StageBusError, match="interface='socketcan' channel='nosuchcan9'"):
        BlockHarness(CanStage, {"interface": "socketcan", "channel": "nosuchcan9"})


def test_a_persistent_drive_fault_is_latched_and_reported_in_status_and_metrics():
    h = BlockHarness(
        CanStage, {**PARAMS, "channel": "ultrafine-block-fault", "max_fault_resets": 2}
    )
    try:
        h.block._sim.inject_fault(code=0x5000, resets_to_clear=None)
        deadline, t_us = time.monotonic() + 3.0, 0
        while not h.block.driver.faults.latched and time.monotonic() < deadline:
            h.tick(at_us=t_us)
            time.sleep(0.01)
            t_us += 10_000
        h.tick(at_us=t_us)
        assert h.outputs["state"][-1].status & STATUS_FAULT
        m = {k.removeprefix(f"{h.block.name}_"): v for k, v in h.metrics.items()}
        assert m["drive_faults"] == 1 and m["fault_resets"] == 2 and m["fault_latched"] == 1
        assert any("latched" in w for w in h.context.warnings)
    finally:
        h.stop()
