"""The stabilisation controller: a PID per axis from the filter's position to stage targets."""

from __future__ import annotations

import math

import numpy as np

from ultrafine.blocks.control.dither import Dither
from ultrafine.blocks.messages.harmonics import HarmonicModel
from ultrafine.blocks.messages.perception import FilterState
from ultrafine.blocks.messages.stage import StageCommand, StageState, StepGain
from ultrafine.blocks.messages.stage_history import position_seen, reports_for
from ultrafine.blocks.sensor import SENSOR
from ultrafine.runtime.block import Block, Input, Output, every, on
from ultrafine.runtime.params import Param, ParamError


class PointingPid(Block):
    """Paper section 4.4: e = setpoint - y, y the Kalman filter's image position (px);
    u = Kp e + Ki int(e) + Kd de/dt is the image shift to make, turned into an absolute
    stage target (a stage move of +d um shifts the image by -d / pitch px, so the target
    moves by -u * pitch). The derivative acts on the measurement, low-pass filtered;
    optional feed-forward of the filter's velocity over ``lead_ms`` (the loop's delay).
    Output is limited in size (travel) and slew (um per s); the integrator stops
    (anti-windup) while the output is limited. Invalid estimates hold the last target
    and freeze the integrator: silence is not an error to act on; so do estimates older
    than ``max_age_ms`` on arrival (a loop overrun: stale work). An optional circular
    dither keeps a stabilised star field moving enough to make events. Every command
    carries a time-to-live (``command_ttl_ms``): a stage holds when it runs out with no
    newer command (a dead or partitioned controller means hold, fault row 13).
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
    harmonics = Input(
        HarmonicModel,
        doc="periodic image motion to cancel by feed-forward (reaction-wheel harmonics)",
        required=False,
    )
    step_gain = Input(
        StepGain,
        doc="a stepping stage's step gain (fault row 6): corrections are divided by it",
        required=False,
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
    pitch_um = Param(SENSOR.pitch_um, doc="pixel pitch: image px to stage um", unit="um", gt=0)
    stage_window_ms = Param(
        0.0,
        doc="the stage position an estimate saw is its mean over this window centred on the "
        "estimate's time (its event window; 0: the position at that time)",
        unit="ms",
        min=0,
    )
    dither_um = Param(
        0.0,
        doc="radius of a circular dither added to the targets: a stabilised star field "
        "stops making events, a known small motion keeps it visible (0: off)",
        unit="um",
        min=0,
    )
    dither_hz = Param(
        25.0, doc="dither frequency (a whole number of turns per event window)", unit="Hz", gt=0
    )
    dither_adaptive = Param(
        False,
        doc="the dither's radius follows the estimates: up to dither_um while they find too "
        "few stars, shrinking to 0 while the field's own motion makes events (dither.py)",
    )

    command_hz = Param(
        0.0,
        doc="also send the target at this rate between estimates, so fast feed-forward "
        "and dither reach the stage smoothly (0: one command per estimate)",
        unit="Hz",
        min=0,
    )
    feedforward_lead_ms = Param(
        1.0,
        doc="harmonics are sent this much ahead: the stage's latency (the simulated "
        "stage's 1 ms; its servo follows the command's ramp)",
        unit="ms",
        min=0,
    )
    coast_ms = Param(
        500.0,
        doc="without estimates the target's ramp goes on this long, then stops",
        unit="ms",
        min=0,
    )

    max_age_ms = Param(
        1000.0,
        doc="an estimate older than this when it arrives (a loop overrun, a stalled "
        "upstream) is not acted on: the target holds, counted in <name>_stale_estimates",
        unit="ms",
        gt=0,
    )

    command_ttl_ms = Param(
        1000.0,
        doc="each command's time-to-live: a stage drops one that arrives later and holds "
        "when the last one runs out (0: no expiry). Must exceed two resend periods "
        "(command_hz) and, without resends, coast_ms (the ramp the PID still means)",
        unit="ms",
        min=0,
    )

    @classmethod
    def check_params(cls, values: dict) -> None:
        ttl_ms, hz = values["command_ttl_ms"], values["command_hz"]
        if ttl_ms > 0 and hz > 0 and ttl_ms <= 2000 / hz:
            raise ParamError(
                f"command_ttl_ms ({ttl_ms:g}) must exceed two resend periods "
                f"({2000 / hz:g} ms at command_hz {hz:g})"
            )
        if ttl_ms > 0 and hz == 0 and ttl_ms <= values["coast_ms"]:
            raise ParamError(
                f"command_ttl_ms ({ttl_ms:g}) must exceed coast_ms ({values['coast_ms']:g}) "
                "when command_hz is 0: the stage would stop a ramp the PID still means"
            )

    def start(self) -> None:
        self.stage.keep_at_least(reports_for(self.stage_window_ms))
        self.target = np.zeros(2)  # um, absolute, without the dither
        self.target_t_us = 0
        self.v_um_s = np.zeros(2)
        self.integral = np.zeros(2)
        self.d_filtered = np.zeros(2)
        self.last_y: np.ndarray | None = None
        self.last_t_us: int | None = None
        self.seq = 0
        self.saturated = self.commands = self.stale = self.clamped = 0
        self.dither = Dither(self.dither_um, self.dither_hz, self.dither_adaptive)
        self.estimates, self.dither_sum_um = 0, 0.0  # the dither's radius summed over them

    @on(estimate)
    def control(self, s: FilterState) -> None:
        self.dither.observe(s.valid, s.inliers, s.map_stars, s.t_us)
        self.estimates += 1
        self.dither_sum_um += self.dither.now_um
        if not s.valid:
            self._hold()
            return
        if self.clock.now_us() - s.t_us > self.max_age_ms * 1000:  # stale work: dropped
            self.stale += 1
            if self.stale == 1:
                self.warn(f"{self.name}: an estimate {self.clock.now_us() - s.t_us} us old: held")
            self.metric(f"{self.name}_stale_estimates", self.stale)
            self._hold()
            return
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
        base = self._base_um(t_us)
        g = self.step_gain.latest
        wanted = base - u * self.pitch_um / (1.0 if g is None else np.array([g.gain_x, g.gain_y]))
        limited = self._limit(wanted, dt)
        if np.allclose(limited, wanted):
            # anti-windup: integrate only while not limited; and not across a silence
            # longer than coast_ms (no information then: no kick from it afterwards)
            self.integral += e * (dt if dt * 1000 <= self.coast_ms else 0.0)
        else:
            self.saturated += 1
        self.target = limited
        self.target_t_us = self.clock.now_us()
        self.last_y, self.last_t_us = y, t_us
        self.commands += 1
        # the stage follows the image's drift between loop updates (a ramp, not steps)
        v_um_s = np.array([s.vx_px_s, s.vy_px_s]) * self.pitch_um * self.velocity_feedforward
        self.v_um_s = np.clip(v_um_s, -self.slew_um_s, self.slew_um_s)
        self._send(limited, self.v_um_s)

    def _base_um(self, t_us: int) -> np.ndarray:
        """Where the correction starts from (a Smith predictor): the stage where the
        estimate at ``t_us`` saw it, moved on by (1 - kp) of what it has done since (its
        latest report, less the dither and harmonics added to the targets). The loop then
        aims kp of the way from where the stage is now to where the image will be, so
        under a steady drift it settles on it; from where the stage was (kp < 1) it lagged
        by (1 - kp) / kp of the loop's delay times the drift (the flexure at 500 Hz on
        perception v2, 35 ms of sensor latency: 2.5 arcsec along each side of the square).
        Without the stage wired: the last target."""
        seen = position_seen(self.stage.history, t_us, self.stage_window_ms, self.target)
        latest = self.stage.latest
        if latest is None or self.kp == 1.0:
            return seen
        now_um = np.array([latest.x_um, latest.y_um])
        if self.dither.on:
            now_um = now_um - self.dither.offset_um(latest.t_us)
        model = self.harmonics.latest
        if model is not None:
            now_um = now_um - self.pitch_um * np.array(model.at(latest.t_us / 1e6)[:2])
        return seen + (1.0 - self.kp) * (now_um - seen)

    def _hold(self) -> None:
        """No estimate: nothing integrates on no information and the target holds. Its
        ramp goes on for ``coast_ms`` (a short loss of the field mid-drift), then stops
        where it got to: a velocity that is no longer measured is not followed for ever.
        A dither goes on all the while: a still star field makes no events to find."""
        now_us = self.clock.now_us()
        if np.any(self.v_um_s) and (now_us - self.target_t_us) / 1000 >= self.coast_ms:
            self.target = np.clip(self._ramp_now(), -self.travel_um, self.travel_um)
            self.target_t_us, self.v_um_s = now_us, np.zeros(2)
            self._send(self.target, self.v_um_s)
        elif self.dither.on:
            self._send(self._ramp_now(), self.v_um_s)

    @every("command_hz")
    def resend(self, t_us: int) -> None:
        """Between estimates: the target where its ramp has got to, with dither and
        feed-forward as of now."""
        if self.commands:
            self._send(self._ramp_now(), self.v_um_s)

    def _ramp_now(self) -> np.ndarray:
        """Where the last target's ramp has got to by now (um)."""
        return self.target + self.v_um_s * ((self.clock.now_us() - self.target_t_us) / 1e6)

    def _send(self, target_um: np.ndarray, v_um_s: np.ndarray) -> None:
        now_us = self.clock.now_us()
        model = self.harmonics.latest
        if model is not None:  # the stage follows the image: +x px of motion, +x * pitch
            x, y, vx, vy = model.at(now_us / 1e6 + self.feedforward_lead_ms / 1000)
            target_um = target_um + self.pitch_um * np.array([x, y])
            v_um_s = v_um_s + self.pitch_um * np.array([vx, vy])
        if self.dither.on:
            target_um = target_um + self.dither.offset_um(now_us)
        # what is added to a limited target (dither, harmonics) must not push the stage
        # beyond its travel either: clamped, and counted in <name>_clamped_commands
        inside = np.clip(target_um, -self.travel_um, self.travel_um)
        if not np.array_equal(inside, target_um):
            self.clamped += 1
            target_um = inside
        self.seq += 1
        self.command.publish(
            StageCommand(
                t_us=now_us,
                x_um=float(target_um[0]),
                y_um=float(target_um[1]),
                seq=self.seq,
                vx_um_s=float(v_um_s[0]),
                vy_um_s=float(v_um_s[1]),
                ttl_ms=float(self.command_ttl_ms),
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
        self.metric(f"{self.name}_clamped_commands", self.clamped)
        if self.dither_um > 0:  # the mean radius over the estimates: what the dither cost
            self.metric(f"{self.name}_dither_mean_um", self.dither_sum_um / max(self.estimates, 1))
