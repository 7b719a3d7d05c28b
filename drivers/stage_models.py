"""Physical models of the piezo stages that move the sensor package (two axes, in um).

Both take absolute targets and are advanced in time; both report their actual position
and status flags (``STATUS_*``). They are plain classes, used by the simulated stage block
and by the simulated CANopen drive alike, so the real driver and the direct graph move
the same physics.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

STATUS_MOVING = 1
STATUS_LIMIT_X = 2
STATUS_LIMIT_Y = 4
STATUS_FAULT = 8
STATUS_HOLD = 16
STATUS_RECENTRE = 32  # held at a travel limit: asks for an attitude offload (row 4)


@dataclasses.dataclass
class StepperParams:
    """A stepping (stick-slip / inertia) piezo stage, like the paper's."""

    step_nm: float = 50.0  # nominal step
    up_down_ratio: float = 1.1  # steps towards + are this much longer than towards -
    step_sigma: float = 0.05  # relative step-size scatter
    max_step_hz: float = 2000.0  # steps per second per axis
    travel_um: float = 500.0  # +- travel: an inertia drive with 1 mm of stroke
    missed_step_prob: float = 0.002
    step_gain: float = 1.0  # true step / nominal step: a drifted step size (fault row 6)
    encoder: bool = True  # False: steps are counted, not measured (an open-loop stepper)


class StepperStage:
    """Quantised steps towards the target, limited in rate, uneven, sometimes missed.

    With an encoder the steps go on until the measured position reaches the target.
    Without one the controller counts nominal steps: ``counted`` reaches the target,
    while the true ``pos`` is off by every missed step and by ``step_gain``; the stage
    can only report ``counted`` (``reported``)."""

    def __init__(self, p: StepperParams, rng: np.random.Generator) -> None:
        self.p, self.rng = p, rng
        self.pos = np.zeros(2)
        self.counted = np.zeros(2)  # nominal steps taken, as a position (um)
        self.target = np.zeros(2)
        self._credit = np.zeros(2)  # fractional steps the rate limit allows
        self.status = 0

    def set_target(self, x_um: float, y_um: float, vx_um_s: float = 0.0, vy_um_s: float = 0.0):
        """Aim at (x, y); a stepper steps towards where the target is at each update, so
        the velocity is not used."""
        # not clipped: a target beyond the travel drives the stepper into its end stop,
        # where it sits (LIMIT status) and goes on stepping until the target changes
        self.target = np.array([x_um, y_um], dtype=float)

    def advance(self, dt_s: float) -> None:
        p = self.p
        step_up = p.step_nm * 1e-3 * 2 * p.up_down_ratio / (1 + p.up_down_ratio)
        step_down = p.step_nm * 1e-3 * 2 / (1 + p.up_down_ratio)
        self._credit = np.minimum(self._credit + p.max_step_hz * dt_s, p.max_step_hz * dt_s + 1)
        moving = False
        feedback = self.pos if p.encoder else self.counted
        for axis in range(2):
            err = self.target[axis] - feedback[axis]
            size = step_up if err > 0 else step_down
            n = min(int(abs(err) / size + 0.5), int(self._credit[axis]))
            if n <= 0:
                continue
            self._credit[axis] -= n
            sizes = size * p.step_gain * (1 + p.step_sigma * self.rng.standard_normal(n))
            sizes[self.rng.random(n) < p.missed_step_prob] = 0.0
            self.pos[axis] += math.copysign(float(sizes.sum()), err)
            self.counted[axis] += math.copysign(n * size, err)
            moving = True
        self.pos = np.clip(self.pos, -p.travel_um, p.travel_um)
        self.counted = np.clip(self.counted, -p.travel_um, p.travel_um)
        self.status = _status(self.reported, p.travel_um, moving)

    @property
    def reported_velocity(self) -> np.ndarray:
        """A stepper's steps are instantaneous: between reports it has no velocity to give."""
        return np.zeros(2)

    @property
    def reported(self) -> np.ndarray:
        """What the stage can say of its position: measured, or counted without an encoder."""
        return self.pos if self.p.encoder else self.counted


@dataclasses.dataclass
class FlexureParams:
    """A flexure-guided piezo stage: continuous, fast, with hysteresis and creep."""

    travel_um: float = 500.0  # +- travel: a long-stroke flexure stage
    natural_hz: float = 400.0  # resonance of the mechanics
    damping: float = 0.7
    hysteresis_um: float = 0.02  # half-width of the backlash band (closed-loop class stage)
    creep_fraction: float = 0.01  # extra motion after a step, of the step's size
    creep_tau_s: float = 1.0


class FlexureStage:
    """Second-order response to a command passed through backlash (hysteresis), plus creep."""

    def __init__(self, p: FlexureParams, rng: np.random.Generator) -> None:
        self.p = p
        self.pos = np.zeros(2)
        self.vel = np.zeros(2)
        self.target = np.zeros(2)
        self.target_v = np.zeros(2)  # um/s: the target ramps on between set_target calls
        self._played = np.zeros(2)  # the command after the hysteresis band
        self._creep = np.zeros(2)
        self.status = 0

    def set_target(self, x_um: float, y_um: float, vx_um_s: float = 0.0, vy_um_s: float = 0.0):
        """Aim at (x, y), moving on at (vx, vy) until the next call: the stage's servo
        follows a ramp within its update period rather than a staircase of targets."""
        self.target = np.clip([x_um, y_um], -self.p.travel_um, self.p.travel_um)
        self.target_v = np.array([vx_um_s, vy_um_s], dtype=float)

    def advance(self, dt_s: float) -> None:
        p = self.p
        h = p.hysteresis_um
        w = 2 * math.pi * p.natural_hz
        # semi-implicit Euler in sub-steps well below the resonance period; the target
        # ramps, the hysteresis band and the creep follow it each sub-step
        n = max(1, int(math.ceil(dt_s * w / 0.2)))
        h_dt = dt_s / n
        decay = math.exp(-h_dt / p.creep_tau_s)
        start = target = self.target  # within the travel: set_target clipped it
        ramping = bool(self.target_v.any())
        for j in range(1, n + 1):
            if ramping:
                target = np.clip(start + self.target_v * (j * h_dt), -p.travel_um, p.travel_um)
            before = self._played
            self._played = np.clip(before, target - h, target + h)
            # creep: a step first reaches (1 - c) of its size and creeps the rest in creep_tau_s
            self._creep = (self._creep + (self._played - before) * p.creep_fraction) * decay
            acc = w * w * (self._played - self._creep - self.pos) - 2 * p.damping * w * self.vel
            self.vel = self.vel + acc * h_dt
            self.pos = self.pos + self.vel * h_dt
        self.target = target
        self.pos = np.clip(self.pos, -p.travel_um, p.travel_um)
        moving = bool(np.any(np.abs(self.vel) > 1.0))  # um/s
        self.status = _status(self.pos, p.travel_um, moving)

    @property
    def reported(self) -> np.ndarray:
        """A flexure stage measures its position (capacitive sensors)."""
        return self.pos

    @property
    def reported_velocity(self) -> np.ndarray:
        """And its velocity (the sensors' rate; 0 on an axis held at its travel limit)."""
        at_limit = np.abs(self.pos) >= self.p.travel_um - 1e-9
        return np.where(at_limit, 0.0, self.vel)


def _status(pos: np.ndarray, travel: float, moving: bool) -> int:
    status = STATUS_MOVING if moving else 0
    if abs(pos[0]) >= travel - 1e-9:
        status |= STATUS_LIMIT_X
    if abs(pos[1]) >= travel - 1e-9:
        status |= STATUS_LIMIT_Y
    return status
