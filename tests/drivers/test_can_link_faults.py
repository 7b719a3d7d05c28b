"""Fault row 7 on a python-can virtual bus: SDO timeouts while re-enabling (a drive that
heartbeats but does not answer) are retried a capped number of times, then latched for
the operator; re-enabling after the acknowledgement starts where the stage stands (no
jump). A failing interface (bus-off) holds the stage and does not kill the cycle."""

from __future__ import annotations

import itertools
import time

import pytest
from can_rig import keep_commanding, wait_for

from ultrafine.drivers import cia402 as c
from ultrafine.drivers.canopen_stage import CanopenStage, StageBusConfig
from ultrafine.drivers.sim_drive import SimDrive

_names = itertools.count()


@pytest.fixture
def link():
    channel = f"ultrafine-link-{next(_names)}"
    drive = SimDrive(channel, model="flexure", travel_um=50.0).start()
    warnings: list[str] = []
    drv = CanopenStage(
        StageBusConfig(
            channel=channel,
            travel_um=20.0,
            max_speed_um_s=200.0,
            heartbeat_ms=20,
            heartbeat_lost_ms=120,
            sdo_timeout_s=0.05,
            max_reenable_tries=3,
            reenable_wait_ms=100.0,
        ),
        on_warning=warnings.append,
    )
    drv.open()
    yield drive, drv, warnings
    drv.close()
    drive.stop()


def test_sdo_timeouts_are_retried_a_capped_number_of_times_then_latched(link):
    drive, drv, warnings = link
    keep_commanding(drv, 3.0, -2.0, 0.15)
    drive.mute_sdo(True)
    drive.set_heartbeat(False)
    wait_for(lambda: not drv.online, timeout_s=1.0, what="heartbeat loss")
    stopped = drive.position_um
    t0 = time.monotonic()
    drive.set_heartbeat(True)  # back on the bus, but every SDO transfer times out
    wait_for(lambda: drv.reenable_latched, timeout_s=3.0, what="latch")
    latched_s = time.monotonic() - t0
    assert drv.reenable_failures == 3 and sum("re-enable failed" in w for w in warnings) == 3
    assert "latched, waiting for the operator" in warnings[-1]
    assert drv.snapshot().fault_latched and latched_s < 1.5  # 3 x (timeouts + 100 ms)
    time.sleep(0.4)
    assert drv.reenable_failures == 3  # no more tries until the operator says so
    assert max(abs(a - b) for a, b in zip(drive.position_um, stopped, strict=True)) < 0.05
    drive.mute_sdo(False)
    assert drv.acknowledge_fault()
    wait_for(lambda: drv.online, timeout_s=2.0, what="re-enable after the acknowledgement")
    assert drive.states == (c.OPERATION_ENABLED,) * 2 and drv.reenable_failures == 0
    snap = drv.snapshot()
    here = drive.position_um
    assert abs(snap.setpoint_x_um - here[0]) < 0.05 and abs(snap.setpoint_y_um - here[1]) < 0.05
    time.sleep(0.1)  # held where it stands: no jump to the old target
    assert max(abs(a - b) for a, b in zip(drive.position_um, here, strict=True)) < 0.05
    keep_commanding(drv, 6.0, 0.0, 0.15)
    assert abs(drive.position_um[0] - 6.0) < 0.3


def test_a_failing_interface_holds_and_the_cycle_survives(link):
    drive, drv, warnings = link
    keep_commanding(drv, 4.0, 0.0, 0.15)
    drv.network.notifier.stop()  # the interface is gone (bus-off): nothing comes in
    drv.network.bus.shutdown()  # and every send fails
    wait_for(lambda: drv.bus_errors >= 1 and not drv.online, timeout_s=1.0, what="bus error")
    assert any("CAN bus error" in w for w in warnings)
    # the drive misses the master's heartbeat and quick-stops itself, where it is
    wait_for(lambda: drive.master_quick_stops >= 1, timeout_s=1.0, what="drive quick stop")
    here = drive.position_um
    keep_commanding(drv, 10.0, 0.0, 0.15)  # upstream goes on: nothing moves
    assert max(abs(a - b) for a, b in zip(drive.position_um, here, strict=True)) < 0.05
    assert drv._thread is not None and drv._thread.is_alive()  # the cycle goes on
