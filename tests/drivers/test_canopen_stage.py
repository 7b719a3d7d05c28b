"""The CANopen stage driver against the simulated CiA 402 drive on a virtual bus."""

from __future__ import annotations

import math
import time

import pytest
from can_rig import keep_commanding, wait_for

from ultrafine.drivers import cia402 as c
from ultrafine.drivers.canopen_stage import CanopenStage, StageBusConfig, StageBusError

OE = (c.OPERATION_ENABLED, c.OPERATION_ENABLED)


@pytest.mark.parametrize("rig", ["flexure", "stepper"], indirect=True)
def test_enable_reaches_operation_enabled(rig):
    drive, drv = rig
    assert drive.states == OE
    assert drive.nmt_state == "OPERATIONAL"
    wait_for(lambda: drv.snapshot().states == OE, what="statusword by TPDO")
    mode = c.MODE_CSP if drv.cfg.mode == "flexure" else c.MODE_PROFILE_POSITION
    assert [a.mode for a in drive.axes] == [mode, mode]


@pytest.mark.parametrize("rig", ["flexure", "stepper"], indirect=True)
def test_targets_move_the_stage(rig):
    drive, drv = rig
    keep_commanding(drv, 4.0, -2.0, 0.25)
    wait_for(
        lambda: abs(drive.position_um[0] - 4.0) < 0.3 and abs(drive.position_um[1] + 2.0) < 0.3,
        what="stage at target",
    )
    wait_for(lambda: abs(drv.snapshot().x_um - drive.position_um[0]) < 0.3, what="TPDO")


def test_repeated_command_does_not_double_the_motion(rig):
    drive, drv = rig
    keep_commanding(drv, 3.0, 0.0, 0.3)  # thirty times the same absolute target
    keep_commanding(drv, 3.0, 0.0, 0.1)
    assert abs(drive.position_um[0] - 3.0) < 0.3
    assert drive.axes[0].target_nm == 3000


def test_travel_and_rate_clamps(rig):
    drive, drv = rig
    t0 = time.monotonic()
    drv.command(1000.0, -1000.0)
    wait_for(lambda: drv.snapshot().setpoint_x_um >= 10.0, what="half way")
    elapsed_s = time.monotonic() - t0
    # 10 um at 200 um/s takes 50 ms at the least
    assert elapsed_s >= 0.045
    keep_commanding(drv, 1000.0, -1000.0, 0.15)
    snap = drv.snapshot()
    assert (snap.setpoint_x_um, snap.setpoint_y_um) == (20.0, -20.0)
    assert snap.at_limit == (True, True)
    assert drv.guard.clamped >= 1
    assert abs(drive.position_um[0] - 20.0) < 0.5  # within the driver's travel, not 50


def test_nan_and_inf_are_rejected_and_counted(rig):
    drive, drv = rig
    keep_commanding(drv, 2.0, 1.0, 0.1)
    assert not drv.command(math.nan, 0.0)
    assert not drv.command(0.0, math.inf)
    assert not drv.command(-math.inf, math.nan)
    assert drv.guard.rejected_nonfinite == 3
    time.sleep(0.05)
    assert abs(drv.snapshot().setpoint_x_um - 2.0) < 1e-9
    assert abs(drive.axes[0].target_nm - 2000) <= 1


def test_hold_after_the_command_deadline(rig):
    drive, drv = rig
    # -20 to +20 um at 200 um/s takes 200 ms; one command only, so the deadline (150 ms)
    # freezes the set-point about 10 um short of the target
    keep_commanding(drv, -20.0, 0.0, 0.25)
    drv.command(20.0, 0.0)
    wait_for(lambda: drv.snapshot().holding, timeout_s=1.0, what="hold")
    held = drv.snapshot().setpoint_x_um
    time.sleep(0.1)
    snap = drv.snapshot()
    assert snap.holding and snap.setpoint_x_um == held
    assert drv.guard.holds == 1 and 0.0 < held < 18.0
    assert drive.axes[0].target_nm == c.um_to_nm(held)


def test_quick_stop_on_drive_heartbeat_loss(rig):
    drive, drv = rig
    keep_commanding(drv, 2.0, 2.0, 0.1)
    drive.set_heartbeat(False)
    wait_for(lambda: not drv.online, timeout_s=1.0, what="driver to see the loss")
    wait_for(
        lambda: drive.states == (c.QUICK_STOP_ACTIVE,) * 2,
        timeout_s=1.0,
        what="drive in quick stop",
    )
    assert drv.quick_stops == 1
    stopped = drive.position_um
    keep_commanding(drv, 10.0, 10.0, 0.1)  # upstream goes on: nothing moves
    assert max(abs(a - b) for a, b in zip(drive.position_um, stopped, strict=True)) < 0.05


def test_reconnect_rereads_the_position_and_enables_without_a_jump(rig):
    drive, drv = rig
    keep_commanding(drv, 5.0, 0.0, 0.15)
    drive.drop_off_bus()
    wait_for(lambda: not drv.online, timeout_s=1.0, what="loss")
    drive.rejoin_bus()
    wait_for(lambda: drv.online, timeout_s=2.0, what="re-enable")
    assert drive.states == OE and drv.reconnects == 1
    here = drive.position_um
    assert abs(drv.snapshot().setpoint_x_um - here[0]) < 0.05
    time.sleep(0.1)
    assert max(abs(a - b) for a, b in zip(drive.position_um, here, strict=True)) < 0.05
    keep_commanding(drv, 6.0, 0.0, 0.15)  # fresh commands move it again
    assert abs(drive.position_um[0] - 6.0) < 0.3


def test_reboot_position_unknown_is_held_until_re_referenced(rig):
    """Fault row 9: after a reboot (NMT boot-up) the drive is re-enabled where it stands,
    no jump back, and no command moves it until rereference(); then it follows again."""
    drive, drv = rig
    keep_commanding(drv, 5.0, 5.0, 0.1)
    assert drv.referenced and drv.rereference() is False  # nothing to do
    t0 = time.monotonic()
    drive.reboot(position_um=(-7.0, 3.0))
    wait_for(lambda: drv.reconnects == 1 and drv.online, timeout_s=2.0, what="re-enable")
    back_s = time.monotonic() - t0
    assert not drv.referenced and not drv.snapshot().referenced
    keep_commanding(drv, 5.0, 5.0, 0.2)  # upstream goes on: refused, counted, nothing moves
    assert drive.states == OE and drv.unreferenced_commands >= 10
    x, y = drive.position_um
    assert abs(x + 7.0) < 0.05 and abs(y - 3.0) < 0.05  # no jump back to the old 5, 5
    snap = drv.snapshot()
    assert abs(snap.setpoint_x_um + 7.0) < 1e-6 and abs(snap.setpoint_y_um - 3.0) < 1e-6
    assert drv.rereference() is True and drv.referenced
    keep_commanding(drv, 0.0, 0.0, 0.15)  # 7 um at 200 um/s: 35 ms
    assert max(abs(v) for v in drive.position_um) < 0.3
    assert back_s < 1.0  # enabled (and held) within a second of the boot-up


def test_bus_that_cannot_be_opened_names_interface_and_channel():
    drv = CanopenStage(StageBusConfig(interface="socketcan", channel="nosuchcan9"))
    with pytest.raises(StageBusError, match="interface='socketcan' channel='nosuchcan9'"):
        drv.open()


def test_no_drive_on_the_bus_is_a_clear_error():
    drv = CanopenStage(StageBusConfig(channel="ultrafine-empty", sdo_timeout_s=0.05))
    with pytest.raises(StageBusError, match="no working drive at node 5"):
        drv.open()
