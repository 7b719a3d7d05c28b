"""A simulated drive and the real driver on a fresh python-can virtual bus per test."""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import pytest

from ultrafine.drivers.canopen_stage import CanopenStage, StageBusConfig
from ultrafine.drivers.sim_drive import SimDrive

sys.path.insert(0, str(Path(__file__).parent))  # can_rig, under --import-mode=importlib

_bus_names = itertools.count()


@pytest.fixture
def rig(request):
    """(drive, driver) started on their own virtual channel; ``mode`` via indirect param."""
    mode = getattr(request, "param", "flexure")
    channel = f"ultrafine-test-{next(_bus_names)}"
    drive = SimDrive(channel, model=mode, travel_um=50.0).start()
    drv = CanopenStage(
        StageBusConfig(
            channel=channel,
            mode=mode,
            travel_um=20.0,
            max_speed_um_s=200.0,
            command_deadline_ms=150.0,
            heartbeat_ms=20,
            heartbeat_lost_ms=120,
        )
    )
    drv.open()
    yield drive, drv
    drv.close()
    drive.stop()
