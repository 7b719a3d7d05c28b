"""Fault matrix row 8: a drive fault with its EMCY message, over the virtual CAN bus.

The simulated drive enters FAULT and sends a real EMCY frame; the driver stops sending
targets, tries at most ``max_fault_resets`` resets, and latches for the operator."""

from __future__ import annotations

import time

from can_rig import keep_commanding, wait_for

from ultrafine.drivers import cia402 as c
from ultrafine.drivers.drive_faults import FaultSupervisor

OE = (c.OPERATION_ENABLED, c.OPERATION_ENABLED)


def test_a_transient_fault_is_reset_and_re_enabled_without_a_jump(rig):
    drive, drv = rig
    keep_commanding(drv, 5.0, -3.0, 0.15)
    t0 = time.monotonic()
    drive.inject_fault(code=0x2310, resets_to_clear=1)
    wait_for(lambda: drv.faults.faults == 1, timeout_s=1.0, what="the EMCY to be seen")
    assert drv.faults.code == 0x2310 and not drv.online
    stopped = drive.axes[0].target_nm
    keep_commanding(drv, 10.0, 10.0, 0.05)  # upstream goes on: no target reaches the drive
    assert drive.axes[0].target_nm == stopped
    wait_for(lambda: drv.online, timeout_s=2.0, what="re-enable after the reset")
    recovery_s = time.monotonic() - t0
    assert drive.states == OE and drv.faults.resets == 1 and drv.faults.recoveries == 1
    assert 0.1 <= recovery_s < 0.5  # the 100 ms wait, then one reset and the bring-up
    here = drive.position_um
    snap = drv.snapshot()
    assert abs(snap.setpoint_x_um - here[0]) < 0.05 and abs(snap.setpoint_y_um - here[1]) < 0.05
    assert not snap.fault and not snap.fault_latched
    time.sleep(0.1)  # held where it is (no jump to the 10, 10 sent during the fault)
    assert max(abs(a - b) for a, b in zip(drive.position_um, here, strict=True)) < 0.05
    keep_commanding(drv, 6.0, 0.0, 0.15)  # fresh commands move it again
    assert abs(drive.position_um[0] - 6.0) < 0.3


def test_a_persistent_fault_latches_after_exactly_max_resets_then_the_operator(rig):
    drive, drv = rig
    keep_commanding(drv, 2.0, 2.0, 0.1)
    t0 = time.monotonic()
    drive.inject_fault(code=0x4310, resets_to_clear=None)  # over-temperature: stays
    wait_for(lambda: drv.snapshot().fault_latched, timeout_s=2.0, what="latched")
    latched_s = time.monotonic() - t0
    assert drv.faults.resets == drv.cfg.max_fault_resets == 3
    assert drive.axes[0].fault_resets == drive.axes[1].fault_resets == 3
    assert 0.3 <= latched_s < 1.0  # three resets 100 ms apart
    time.sleep(0.3)  # latched: no reset loop, nothing sent
    assert drv.faults.resets == 3 and drive.axes[0].fault_resets == 3
    assert drive.states == (c.FAULT, c.FAULT) and not drv.online
    target = drive.axes[0].target_nm
    keep_commanding(drv, 9.0, 9.0, 0.05)
    assert drive.axes[0].target_nm == target
    drive.clear_fault()  # the cause is fixed; the operator acknowledges
    assert drv.acknowledge_fault()
    wait_for(lambda: drv.online, timeout_s=1.0, what="re-enable after the acknowledgement")
    assert drive.states == OE and drv.faults.resets == 4 and not drv.snapshot().fault_latched
    assert not drv.acknowledge_fault()  # nothing latched any more


def test_the_fault_policy_on_its_own():
    sup = FaultSupervisor(max_resets=2, wait_s=0.1)
    assert sup.on_fault(0.0, 0x2310) and not sup.on_fault(0.01, 0x2310)  # one fault
    assert not sup.due(0.05) and sup.due(0.1)
    sup.attempt()
    assert not sup.failed(0.1) and not sup.due(0.15) and sup.due(0.2)
    sup.attempt()
    assert sup.failed(0.2) and sup.latched and not sup.due(10.0)
    assert sup.acknowledge(11.0) and sup.due(11.0) and sup.resets == 2
    assert FaultSupervisor(0, 0.1).on_fault(0.0) is True
