"""One axis of the simulated CiA 402 drive: power state machine and position set-point.

Pure logic (no CAN): the simulated drive feeds it controlwords and targets from PDOs and
SDOs, asks it for the statusword, and each physics tick asks where the stage should go.
Positions are integer nanometres as on the bus; the returned set-point is in um.
"""

from __future__ import annotations

from . import cia402 as c


class SimAxis:
    """The CiA 402 state machine of one axis with Profile Position and CSP execution."""

    def __init__(self, limit_min_nm: int, limit_max_nm: int) -> None:
        self.state = c.SWITCH_ON_DISABLED  # NOT READY passes by itself at power-up
        self.mode = c.MODE_PROFILE_POSITION
        self.controlword = 0
        self.target_nm = 0  # object 0x607A as last written
        self.limit_min_nm, self.limit_max_nm = limit_min_nm, limit_max_nm
        self.profile_velocity_nm_s = 0
        self.goal_um = 0.0  # where the axis is going (PP: latched target; CSP: 0x607A)
        self.setpoint_um = 0.0  # what the mechanics are told this tick
        self.setpoint_ack = False
        self.quick_stops = 0
        self.fault_resets = 0  # fault-reset edges seen since the last fault
        self.resets_to_clear: int | None = None  # None: the fault persists

    # ---- inputs -------------------------------------------------------------------------
    def write_target(self, target_nm: int) -> None:
        self.target_nm = int(target_nm)
        if self.state == c.OPERATION_ENABLED and self.mode == c.MODE_CSP:
            self.goal_um = self._limited(self.target_nm)

    def write_controlword(self, cw: int, actual_um: float) -> None:
        rising = cw & ~self.controlword
        self.controlword = cw
        before = self.state
        if self.state == c.FAULT:
            if rising & c.CW_FAULT_RESET:
                self.fault_resets += 1
                if self.resets_to_clear is not None and self.fault_resets >= self.resets_to_clear:
                    self.state = c.SWITCH_ON_DISABLED
        elif not cw & 0x2:  # disable voltage
            self.state = c.SWITCH_ON_DISABLED
        elif not cw & 0x4:  # quick stop
            if self.state == c.OPERATION_ENABLED:
                self.state = c.QUICK_STOP_ACTIVE
                self.quick_stops += 1
            elif self.state != c.QUICK_STOP_ACTIVE:
                self.state = c.SWITCH_ON_DISABLED
        elif cw & 0x87 == c.CW_SHUTDOWN and self.state in (
            c.SWITCH_ON_DISABLED,
            c.SWITCHED_ON,
            c.OPERATION_ENABLED,
        ):
            self.state = c.READY_TO_SWITCH_ON
        elif cw & 0x8F == c.CW_SWITCH_ON and self.state in (
            c.READY_TO_SWITCH_ON,
            c.OPERATION_ENABLED,
        ):
            self.state = c.SWITCHED_ON
        elif cw & 0x8F == c.CW_ENABLE_OPERATION and self.state in (
            c.SWITCHED_ON,
            c.QUICK_STOP_ACTIVE,
        ):
            self.state = c.OPERATION_ENABLED
        if self.state != before:
            self._entered(actual_um)
        if self.state == c.OPERATION_ENABLED and self.mode == c.MODE_PROFILE_POSITION:
            if rising & c.CW_NEW_SETPOINT:
                # bit 6 asks for a relative move: honoured, so a driver that set it would
                # show doubled motion in the tests; the ultrafine driver never sets it
                base = self.goal_um if cw & c.CW_RELATIVE else 0.0
                self.goal_um = base + self._limited(self.target_nm)
                self.setpoint_ack = True
            elif not cw & c.CW_NEW_SETPOINT:
                self.setpoint_ack = False

    def quick_stop(self) -> None:
        """The drive's own fault reaction (a lost master heartbeat): stop where it is."""
        if self.state == c.OPERATION_ENABLED:
            self.state = c.QUICK_STOP_ACTIVE
            self.quick_stops += 1
            self.goal_um = self.setpoint_um

    def fault(self, actual_um: float, resets_to_clear: int | None) -> None:
        """Enter FAULT (motion stops where it is); the ``resets_to_clear``-th fault-reset
        edge clears it, or none does (None: a persistent fault)."""
        self.state = c.FAULT
        self.fault_resets = 0
        self.resets_to_clear = resets_to_clear
        self._entered(actual_um)

    # ---- outputs ------------------------------------------------------------------------
    def statusword(self, actual_um: float) -> int:
        sw = c.STATE_BITS[self.state] | 0x0010 | 0x0200  # voltage enabled, remote
        if self.state == c.SWITCH_ON_DISABLED:
            sw &= ~0x0010
        if self.state != c.QUICK_STOP_ACTIVE and self.state not in (c.FAULT,):
            sw |= 0x0020  # quick stop bit is active-low
        if abs(actual_um - self.goal_um) < 0.1:
            sw |= c.SW_TARGET_REACHED
        if self.setpoint_ack or (self.mode == c.MODE_CSP and self.state == c.OPERATION_ENABLED):
            sw |= c.SW_SETPOINT_ACK
        return sw

    def step(self, dt_s: float) -> float:
        """Advance the set-point by one tick and return it (um)."""
        if self.state == c.OPERATION_ENABLED and self.mode == c.MODE_PROFILE_POSITION:
            v_um_s = self.profile_velocity_nm_s / 1000.0
            err = self.goal_um - self.setpoint_um
            top = v_um_s * dt_s if v_um_s > 0 else abs(err)
            self.setpoint_um += max(-top, min(top, err))
        elif self.state == c.OPERATION_ENABLED:
            self.setpoint_um = self.goal_um
        return self.setpoint_um

    # ---- internals ----------------------------------------------------------------------
    def _entered(self, actual_um: float) -> None:
        # every change of power state holds the actual position; only CSP, whose contract
        # is to follow 0x607A, starts from the target (the driver writes it = actual first)
        self.setpoint_um = self.goal_um = actual_um
        self.setpoint_ack = False
        if self.state == c.OPERATION_ENABLED and self.mode == c.MODE_CSP:
            self.goal_um = self._limited(self.target_nm)

    def _limited(self, target_nm: int) -> float:
        return min(max(target_nm, self.limit_min_nm), self.limit_max_nm) / 1000.0
