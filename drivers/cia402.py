"""CiA 402 vocabulary shared by the stage driver and the simulated drive.

Object indices of axis 1 (x); axis 2 (y) uses the same objects offset by ``AXIS_OFFSET``
(0x800), as multi-axis CiA 402 devices do. Positions on the bus are INTEGER32 nanometres
and velocities UNSIGNED32 nm/s (docs/stage-can.md lists the whole object dictionary).
"""

from __future__ import annotations

from importlib import resources

AXIS_OFFSET = 0x800  # axis n (0-based) lives at index + n * AXIS_OFFSET

CONTROLWORD = 0x6040
STATUSWORD = 0x6041
MODES_OF_OPERATION = 0x6060
MODES_DISPLAY = 0x6061
POSITION_ACTUAL_NM = 0x6064
TARGET_POSITION_NM = 0x607A
SOFTWARE_LIMIT_NM = 0x607D  # sub 1 min, sub 2 max
PROFILE_VELOCITY_NM_S = 0x6081

HEARTBEAT_CONSUMER = 0x1016
HEARTBEAT_PRODUCER_MS = 0x1017

MODE_PROFILE_POSITION = 1
MODE_CSP = 8  # cyclic synchronous position

# Controlword commands (CiA 402 table "device control commands"); bit 6 = 0 always:
# absolute targets only, so a repeated command cannot add up.
CW_DISABLE_VOLTAGE = 0x0000
CW_QUICK_STOP = 0x0002
CW_SHUTDOWN = 0x0006
CW_SWITCH_ON = 0x0007
CW_ENABLE_OPERATION = 0x000F
CW_FAULT_RESET = 0x0080
CW_NEW_SETPOINT = 0x0010  # Profile Position: rising edge takes 0x607A
CW_CHANGE_IMMEDIATELY = 0x0020  # Profile Position: a new set-point replaces the current one
CW_RELATIVE = 0x0040  # never set by the driver

# Statusword bits
SW_TARGET_REACHED = 0x0400
SW_SETPOINT_ACK = 0x1000  # PP: set-point acknowledge; CSP: target position followed

# Power states, with the statusword pattern each shows (mask, value)
NOT_READY = "NOT READY TO SWITCH ON"
SWITCH_ON_DISABLED = "SWITCH ON DISABLED"
READY_TO_SWITCH_ON = "READY TO SWITCH ON"
SWITCHED_ON = "SWITCHED ON"
OPERATION_ENABLED = "OPERATION ENABLED"
QUICK_STOP_ACTIVE = "QUICK STOP ACTIVE"
FAULT = "FAULT"

STATE_BITS = {
    NOT_READY: 0x0000,
    SWITCH_ON_DISABLED: 0x0040,
    READY_TO_SWITCH_ON: 0x0021,
    SWITCHED_ON: 0x0023,
    OPERATION_ENABLED: 0x0027,
    QUICK_STOP_ACTIVE: 0x0007,
    FAULT: 0x0008,
}
_STATE_MASKS = (
    (0x004F, NOT_READY),
    (0x004F, SWITCH_ON_DISABLED),
    (0x006F, READY_TO_SWITCH_ON),
    (0x006F, SWITCHED_ON),
    (0x006F, OPERATION_ENABLED),
    (0x006F, QUICK_STOP_ACTIVE),
    (0x004F, FAULT),
)


def state_of(statusword: int) -> str:
    """The power state a statusword reports (the CiA 402 masks), or 'UNKNOWN'."""
    for mask, name in _STATE_MASKS:
        if statusword & mask == STATE_BITS[name]:
            return name
    return "UNKNOWN"


def axis_index(index: int, axis: int) -> int:
    """The object index of ``index`` for axis 0 (x) or 1 (y)."""
    return index + axis * AXIS_OFFSET


def um_to_nm(value_um: float) -> int:
    """A position in um as the bus's integer nanometres."""
    return int(round(value_um * 1000.0))


def eds_path() -> str:
    """The shipped EDS file of the drive's object dictionary."""
    return str(resources.files("ultrafine.drivers") / "ultrafine_stage.eds")
