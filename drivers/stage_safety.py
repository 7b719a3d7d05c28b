"""The driver's own safety on the set-point, whatever upstream sends.

Targets are clamped to the travel, non-finite ones are rejected and counted, the
set-point moves towards the goal no faster than ``max_speed_um_s`` per axis, and when no
fresh command has come within the deadline the set-point freezes (hold). Plain logic,
time passed in, so it is tested without a bus.
"""

from __future__ import annotations

import math

import numpy as np


class SetpointGuard:
    """Turns upstream commands into a safe absolute set-point (um, two axes)."""

    def __init__(
        self, travel_um: float, max_speed_um_s: float, deadline_ms: float, max_step_s: float = 0.02
    ) -> None:
        self.travel_um = travel_um
        self.max_step_s = max_step_s  # a late cycle moves less, never more than this allows
        self.max_speed_um_s = max_speed_um_s
        self.deadline_s = deadline_ms / 1000.0
        self.setpoint_um = np.zeros(2)
        self.goal_um: np.ndarray | None = None  # None: no fresh command since reset
        self.rejected_nonfinite = 0
        self.clamped = 0
        self.holds = 0  # times the deadline passed and the set-point froze
        self.holding = True
        self._command_s = -math.inf
        self._step_s: float | None = None

    def reset(self, actual_um: np.ndarray, now_s: float) -> None:
        """Start over from the actual position (enable, reconnection): hold there until a
        command newer than this reset arrives, so nothing jumps."""
        self.setpoint_um = np.asarray(actual_um, dtype=float).copy()
        self.goal_um = None
        self.holding = True
        self._command_s = -math.inf
        self._step_s = now_s

    def accept(self, x_um: float, y_um: float, now_s: float) -> bool:
        """Take an absolute target; False (and counted) when it is NaN or infinite."""
        if not (math.isfinite(x_um) and math.isfinite(y_um)):
            self.rejected_nonfinite += 1
            return False
        goal = np.clip([x_um, y_um], -self.travel_um, self.travel_um)
        if goal[0] != x_um or goal[1] != y_um:
            self.clamped += 1
        self.goal_um = goal
        self._command_s = now_s
        return True

    def step(self, now_s: float) -> np.ndarray:
        """The set-point for this cycle. Starting from a hold, the motion counts from the
        command's arrival, not from the last cycle: the rate limit holds from the command on
        (a cycle that was late when the command came would otherwise credit time before it)."""
        since = self._step_s
        if since is not None and self.holding:
            since = max(since, self._command_s)
        dt_s = 0.0 if since is None else min(max(0.0, now_s - since), self.max_step_s)
        self._step_s = now_s
        stale = self.goal_um is None or now_s - self._command_s > self.deadline_s
        if stale:
            if not self.holding and self.goal_um is not None:
                self.holds += 1
            self.holding = True
            return self.setpoint_um
        self.holding = False
        top = self.max_speed_um_s * dt_s
        self.setpoint_um = self.setpoint_um + np.clip(self.goal_um - self.setpoint_um, -top, top)
        return self.setpoint_um
