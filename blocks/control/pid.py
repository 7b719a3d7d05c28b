"""The stabilisation controller: a PID per axis from the filter's position to stage targets."""

from __future__ import annotations

import math

import numpy as np

from ultrafine.blocks.messages.perception import FilterState
from ultrafine.blocks.messages.stage import StageCommand, StageState
from ultrafine.blocks.messages.stage_history import position_at
from ultrafine.runtime.block import Block, Input, Output, on
from ultrafine.runtime.params import Param


class PointingPid(Block):
    """Paper section 4.4: e = setpoint - y, y the Kalman filter's image position (px);
    u = Kp e + Ki int(e) + Kd de/dt is the image shift to make, turned into an absolute
    stage target (a stage move of +d um shifts the image by -d / pitch px, so the target
    moves by -u * pitch). The derivative acts on the measurement, low-pass filtered;
    optional feed-forward of the filter's velocity over ``lead_ms`` (the loop's delay).
    Output is limited in size (travel) and slew (um per s); the integrator stops
    (anti-windup) while the output is limited. Invalid estimates hold the last target
    and freeze the integrator: silence is not an error to act on.
    """

    estimate = Input(FilterState, doc="the Kalman filter's state")
    stage = Input(
        StageState,
        doc="the stage's reported position: when wired, each target is "
        "the position the stage had at the estimate's time plus the correction, so "
        "a slow stage's unfinished moves are not asked for twice",
        required=False,
        keep=512,
    )
    command = Output(StageCommand, doc="absolute stage targets")
    kp = Param(
        0.8, doc="proportional gain (per loop: 1 cancels the error in one step)", min=0, max=2
    )
    ki_hz = Param(0.0, doc="integral gain", unit="1/s", min=0)
    kd_s = Param(0.0, doc="derivative gain", unit="s", min=0)
    derivative_tau_ms = Param(20.0, doc="low-pass on the derivative", unit="ms", gt=0)
    lead_ms = Param(
        0.0,
        doc="velocity feed-forward: aim where the image will be this much later",
        unit="ms",
        min=0,
    )
    velocity_feedforward = Param(
        1.0,
        doc="fraction of the filter's image velocity sent as the target's velocity (0: "
        "step targets)",
        min=0,
        max=2,
    )
    setpoint_x_px = Param(0.0, doc="wanted image position (the map origin: 0)", unit="px")
    setpoint_y_px = Param(0.0, doc="wanted image position", unit="px")
    travel_um = Param(500.0, doc="output limit (+-)", unit="um", gt=0)
    slew_um_s = Param(1000.0, doc="output rate limit", unit="um/s", gt=0)
    pitch_um = Param(4.86, doc="pixel pitch: image px to stage um", unit="um", gt=0)

    def start(self) -> None:
        self.target = np.zeros(2)  # um, absolute
        self.integral = np.zeros(2)
        self.d_filtered = np.zeros(2)
        self.last_y: np.ndarray | None = None
        self.last_t_us: int | None = None
        self.seq = 0
        self.saturated = self.commands = 0

    @on(estimate)
    def control(self, s: FilterState) -> None:
        if not s.valid:
            return  # hold the last absolute target; nothing integrates on no information
        y = np.array([s.x_px, s.y_px])
        t_us = s.t_us
        dt = 0.0 if self.last_t_us is None else max((t_us - self.last_t_us) / 1e6, 0.0)
        # aim where the image will be when the stage gets there: from the estimate's time
        # (its events' mean, tens of ms ago) to now, plus the actuation lead
        ahead_s = (self.clock.now_us() - t_us) / 1e6 + self.lead_ms / 1000
        y_ahead = y + np.array([s.vx_px_s, s.vy_px_s]) * ahead_s
        e = np.array([self.setpoint_x_px, self.setpoint_y_px]) - y_ahead
        if self.last_y is not None and dt > 0:
            a = dt / (self.derivative_tau_ms / 1000 + dt)
            self.d_filtered += a * (-(y - self.last_y) / dt - self.d_filtered)
        u = self.kp * e + self.ki_hz * self.integral + self.kd_s * self.d_filtered
        base = position_at(self.stage.history, t_us, self.target)
        wanted = base - u * self.pitch_um
        limited = self._limit(wanted, dt)
        if np.allclose(limited, wanted):
            self.integral += e * dt  # anti-windup: integrate only while not limited
        else:
            self.saturated += 1
        self.target = limited
        self.last_y, self.last_t_us = y, t_us
        self.seq += 1
        self.commands += 1
        # the stage follows the image's drift between loop updates (a ramp, not steps)
        v_um_s = np.array([s.vx_px_s, s.vy_px_s]) * self.pitch_um * self.velocity_feedforward
        v_um_s = np.clip(v_um_s, -self.slew_um_s, self.slew_um_s)
        self.command.publish(
            StageCommand(
                t_us=self.clock.now_us(),
                x_um=float(limited[0]),
                y_um=float(limited[1]),
                seq=self.seq,
                vx_um_s=float(v_um_s[0]),
                vy_um_s=float(v_um_s[1]),
            )
        )

    def _limit(self, wanted: np.ndarray, dt: float) -> np.ndarray:
        step = self.slew_um_s * dt if dt > 0 else math.inf
        moved = self.target + np.clip(wanted - self.target, -step, step)
        return np.clip(moved, -self.travel_um, self.travel_um)

    def stop(self) -> None:
        self.metric(
            f"{self.name}_saturated_fraction",
            self.saturated / self.commands if self.commands else 0.0,
        )
