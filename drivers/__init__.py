"""Hardware I/O: the CANopen stage driver and its simulated drive (python-can lives here).

Blocks use these classes and never import python-can or canopen themselves.
"""

from .canopen_stage import (
    CanopenStage,
    StageBusConfig,
    StageBusError,
    StageSnapshot,
    check_interface,
)
from .sim_drive import SimDrive

__all__ = [
    "CanopenStage",
    "SimDrive",
    "StageBusConfig",
    "StageBusError",
    "StageSnapshot",
    "check_interface",
]
