"""Bring-up of the stage drive over SDO: heartbeat, PDO mapping, limits, mode, enable.

Called by the driver at start and after every reconnection; it runs while no RPDO is
sent, so SDO and the cyclic traffic never fight over the controlword.
"""

from __future__ import annotations

import time
from typing import Any

from . import cia402 as c

AXES = (0, 1)


class DriveFault(RuntimeError):
    """An axis is in the CiA 402 FAULT state: only a counted fault reset may clear it."""


def configure(node: Any, cfg: Any) -> None:
    """Write heartbeat times, PDO mapping, software limits, profile velocity and mode."""
    node.sdo[c.HEARTBEAT_PRODUCER_MS].raw = cfg.heartbeat_ms
    # the drive watches our heartbeat with the same margin as we watch its
    node.sdo[c.HEARTBEAT_CONSUMER][1].raw = (cfg.master_id << 16) | cfg.heartbeat_lost_ms
    for axis in AXES:
        _map(node.rpdo.map[axis + 1], node, axis, c.CONTROLWORD, c.TARGET_POSITION_NM, 255)
        tpdo = node.tpdo.map[axis + 1]
        tpdo.event_timer = cfg.tpdo_ms
        _map(tpdo, node, axis, c.STATUSWORD, c.POSITION_ACTUAL_NM, 254)
        limits = node.sdo[c.axis_index(c.SOFTWARE_LIMIT_NM, axis)]
        limits[1].raw = -c.um_to_nm(cfg.travel_um)
        limits[2].raw = c.um_to_nm(cfg.travel_um)
        node.sdo[c.axis_index(c.PROFILE_VELOCITY_NM_S, axis)].raw = c.um_to_nm(cfg.max_speed_um_s)
        mode = c.MODE_CSP if cfg.mode == "flexure" else c.MODE_PROFILE_POSITION
        node.sdo[c.axis_index(c.MODES_OF_OPERATION, axis)].raw = mode


def _map(pdo: Any, node: Any, axis: int, first: int, second: int, trans_type: int) -> None:
    pdo.clear()
    pdo.add_variable(c.axis_index(first, axis))
    pdo.add_variable(c.axis_index(second, axis))
    pdo.cob_id = pdo.predefined_cob_id
    pdo.trans_type = trans_type
    pdo.enabled = True
    pdo.save()


def read_actual_um(node: Any) -> list[float]:
    """Both axes' actual positions, read by SDO (not from a possibly stale TPDO)."""
    return [node.sdo[c.axis_index(c.POSITION_ACTUAL_NM, a)].raw / 1000.0 for a in AXES]


def write_targets_nm(node: Any, targets_nm: list[int]) -> None:
    for axis in AXES:
        node.sdo[c.axis_index(c.TARGET_POSITION_NM, axis)].raw = targets_nm[axis]


def reset_faults(node: Any) -> None:
    """One fault-reset edge (0x0080 after 0x0000) on every axis that shows FAULT."""
    for axis in AXES:
        if c.state_of(node.sdo[c.axis_index(c.STATUSWORD, axis)].raw) == c.FAULT:
            cw = c.axis_index(c.CONTROLWORD, axis)
            node.sdo[cw].raw = c.CW_DISABLE_VOLTAGE  # fault reset acts on a rising edge
            node.sdo[cw].raw = c.CW_FAULT_RESET


def enable(node: Any, timeout_s: float) -> None:
    """Walk both axes' CiA 402 state machines up to OPERATION ENABLED (TimeoutError;
    DriveFault when an axis is in FAULT)."""
    deadline = time.monotonic() + timeout_s
    for axis in AXES:
        cw, sw = c.axis_index(c.CONTROLWORD, axis), c.axis_index(c.STATUSWORD, axis)
        while True:
            state = c.state_of(node.sdo[sw].raw)
            if state == c.OPERATION_ENABLED:
                break
            if time.monotonic() > deadline:
                raise TimeoutError(f"axis {axis + 1} stuck in {state}")
            if state == c.FAULT:  # never reset here: resets are counted and capped
                raise DriveFault(f"axis {axis + 1} in FAULT")
            else:
                node.sdo[cw].raw = {
                    c.SWITCH_ON_DISABLED: c.CW_SHUTDOWN,
                    c.NOT_READY: c.CW_SHUTDOWN,
                    c.READY_TO_SWITCH_ON: c.CW_SWITCH_ON,
                    c.SWITCHED_ON: c.CW_ENABLE_OPERATION,
                }.get(state, c.CW_DISABLE_VOLTAGE)  # quick stop or unknown: start over
                time.sleep(0.002)
