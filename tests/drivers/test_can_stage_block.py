"""The CanStage block through BlockHarness, with the simulated drive on a virtual bus."""

from __future__ import annotations

import time

import pytest

from ultrafine.blocks.messages.stage import StageCommand
from ultrafine.blocks.stage.can_stage import CanStage
from ultrafine.drivers.canopen_stage import StageBusError
from ultrafine.drivers.stage_models import (
    STATUS_FAULT,
    STATUS_HOLD,
    STATUS_LIMIT_X,
    STATUS_RECENTRE,
)
from ultrafine.runtime.execution.harness import BlockHarness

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


def _drive_to(h, x_um, y_um, seconds, t_us=0, seq=0):
    """Command (x, y) every 10 ms of wall time for ``seconds``; graph time follows."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        seq += 1
        h.feed("command", StageCommand(t_us=t_us, x_um=x_um, y_um=y_um, seq=seq))
        h.tick(at_us=t_us)
        time.sleep(0.01)
        t_us += 10_000
    return t_us, seq


def test_an_axis_held_at_its_limit_is_held_with_a_re_centre_request():
    """Fault row 4 on the CAN stage: at the driver's travel limit for limit_hold_ms the
    axis is held (HOLD, RECENTRE, a warning, counted); back inside, released."""
    params = {**PARAMS, "channel": "ultrafine-block-limit", "travel_um": 10.0,
              "limit_hold_ms": 200.0}  # fmt: skip
    h = BlockHarness(CanStage, params)
    try:
        t_us, seq = _drive_to(h, 30.0, 1.0, 0.6)  # 10 um at 500 um/s: there in 20 ms
        last = h.outputs["state"][-1]
        assert last.status & STATUS_LIMIT_X and last.status & STATUS_HOLD
        assert last.status & STATUS_RECENTRE and h.block.limits.held == [True, False]
        m = h.metrics
        assert m["block_limit_holds"] == 1 and m["block_recentre_requests"] == 1
        assert any("re-centre requested" in w for w in h.context.warnings)
        held_at = [s for s in h.outputs["state"] if s.status & STATUS_RECENTRE][0].t_us
        at_limit = [s for s in h.outputs["state"] if s.status & STATUS_LIMIT_X][0].t_us
        assert held_at - at_limit >= 200_000  # graph time of the holding deadline
        t_us, seq = _drive_to(h, 2.0, 1.0, 0.3, t_us, seq)  # back inside: released
        last = h.outputs["state"][-1]
        assert not last.status & (STATUS_HOLD | STATUS_RECENTRE | STATUS_LIMIT_X)
        assert abs(last.x_um - 2.0) < 0.3
    finally:
        h.stop()


def test_after_a_drive_reboot_the_stage_reports_unreferenced_until_re_referenced():
    """Fault row 9 through the block: FAULT and HOLD, commands refused, a metric."""
    h = BlockHarness(CanStage, {**PARAMS, "channel": "ultrafine-block-reboot"})
    try:
        t_us, seq = _drive_to(h, 3.0, 0.0, 0.2)
        h.block._sim.reboot(position_um=(-4.0, 1.0))
        deadline = time.monotonic() + 2.0
        while not (h.block.driver.online and h.block.driver.reconnects) and (
            time.monotonic() < deadline
        ):
            time.sleep(0.01)
        t_us, seq = _drive_to(h, 3.0, 0.0, 0.2, t_us, seq)
        last = h.outputs["state"][-1]
        assert last.status & STATUS_FAULT and last.status & STATUS_HOLD
        assert h.metrics["block_unreferenced"] == 1
        assert abs(last.x_um + 4.0) < 0.1  # held where it came up: fine pointing refused
        assert h.block.rereference()
        t_us, seq = _drive_to(h, 3.0, 0.0, 0.3, t_us, seq)
        last = h.outputs["state"][-1]
        assert not last.status & STATUS_FAULT and abs(last.x_um - 3.0) < 0.3
        assert h.metrics["block_unreferenced"] == 0
    finally:
        h.stop()


def test_an_unknown_interface_is_a_graph_error_not_a_failed_start():
    from ultrafine.runtime.params import ParamError

    with pytest.raises(
        ParamError, match="no interface 'socketcn' \\(did you mean 'socketcan'\\?\\)"
    ):
        CanStage.resolve_params({"interface": "socketcn"})
    # a bus that exists in name but cannot be opened fails at start: an I/O error, whose
    # message a run prints as its one line (no traceback)
    assert issubclass(StageBusError, OSError)
