"""The driver's fault policy (fault matrix row 8): stop, a capped number of resets, latch.

A drive fault (an EMCY message, or FAULT in the statusword) stops the cycle: no new
targets are sent. The driver then tries at most ``max_resets`` fault resets, ``wait_s``
apart; each one that fails counts. After the last failure the supervisor latches: no
more resets until an operator calls ``acknowledge`` (which grants a fresh budget). Plain
logic, time passed in; the CAN side lives in ``canopen_stage``.
"""

from __future__ import annotations


class FaultSupervisor:
    """Counts faults and resets; says when the next reset is due; latches at the cap."""

    def __init__(self, max_resets: int, wait_s: float) -> None:
        if max_resets < 0:
            raise ValueError(f"max_resets must be >= 0, got {max_resets}")
        self.max_resets, self.wait_s = max_resets, wait_s
        self.active = False  # a fault is being handled: nothing is sent to the drive
        self.latched = False  # resets used up: waiting for the operator
        self.attempts = 0  # resets tried for the current fault
        self.faults = 0  # faults seen (each counted once, however many EMCYs it sends)
        self.resets = 0  # fault resets tried, in all
        self.recoveries = 0  # faults cleared by a reset
        self.code: int | None = None  # EMCY error code of the current fault, if one came
        self.since_s = 0.0
        self._due_s = 0.0

    def on_fault(self, now_s: float, code: int | None = None) -> bool:
        """A fault is seen; True when it is a new one (not already being handled)."""
        if code is not None:
            self.code = code
        if self.active:
            return False
        self.active, self.attempts, self.faults = True, 0, self.faults + 1
        self.since_s, self._due_s = now_s, now_s + self.wait_s
        if self.max_resets == 0:
            self.latched = True
        return True

    def due(self, now_s: float) -> bool:
        """Whether a reset should be tried now."""
        return self.active and not self.latched and now_s >= self._due_s

    def attempt(self) -> int:
        """Count a reset about to be tried; its number (1 .. max_resets)."""
        self.attempts += 1
        self.resets += 1
        return self.attempts

    def failed(self, now_s: float) -> bool:
        """The reset did not clear the fault; True when that was the last one (latched)."""
        if self.attempts >= self.max_resets:
            self.latched = True
        else:
            self._due_s = now_s + self.wait_s
        return self.latched

    def cleared(self) -> None:
        """The reset worked and the drive is enabled again."""
        self.active, self.latched, self.attempts, self.code = False, False, 0, None
        self.recoveries += 1

    def acknowledge(self, now_s: float) -> bool:
        """The operator's go-ahead: a fresh reset budget, the first reset at once. False
        when nothing was latched."""
        if not self.latched:
            return False
        self.latched, self.attempts, self._due_s = False, 0, now_s
        return True
