"""Manoeuvres of the platform: attitude steps and slews, drawn at random from the graph's
seed (the test scenarios of issue 16: data no tracker was tuned for).

- ``attitude_steps``: a jump of the field every few seconds (a thruster firing, a wheel
  desaturation, a slew settling): each one ``min_arcsec`` .. ``max_arcsec`` in a random
  direction, taken within ``rise_ms`` along a smooth (raised-cosine) profile, then held.
- ``slews``: holds of ``hold_min_s`` .. ``hold_max_s`` between slews of ``slew_min_s`` ..
  ``slew_max_s`` at ``speed_min_arcsec_s`` .. ``speed_max_arcsec_s`` in a random direction,
  with ``ramp_s`` of constant acceleration at each end (trapezoidal velocity).

Both are generated lazily in time order and evaluated in closed form, so any time can be
asked for and the same seed gives the same motion however it is sampled.
"""

from __future__ import annotations

import math

import numpy as np


class _Events:
    """Events at increasing times, drawn on demand until they cover the times asked for."""

    def __init__(self, rng: np.random.Generator, first_s: float) -> None:
        self.rng = rng
        self.start = np.zeros(0)  # event start times, s
        self.before = np.zeros((1, 2))  # the displacement of all the events before each one
        self.next_s = first_s

    def _draw_one(self) -> tuple[np.ndarray, float]:
        """Draw the event starting at ``self.next_s``: its whole displacement, and the time
        after it."""
        raise NotImplementedError

    def _at(self, t: np.ndarray, last: np.ndarray) -> np.ndarray:
        """(n, 2) displacement at times ``t``, ``last`` the newest event begun by each (-1:
        none)."""
        raise NotImplementedError

    def _heading(self) -> np.ndarray:
        """A random direction (unit vector)."""
        angle = self.rng.uniform(0.0, 2 * math.pi)
        return np.array([math.cos(angle), math.sin(angle)])

    def cover(self, t_max: float) -> None:
        while self.next_s <= t_max:
            self.start = np.append(self.start, self.next_s)
            delta, self.next_s = self._draw_one()
            self.before = np.vstack([self.before, self.before[-1] + delta])

    def sample(self, t: np.ndarray):
        """(x, y) displacement at times ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        if t.size:
            self.cover(float(t.max()))
        out = self._at(t, np.searchsorted(self.start, t, side="right") - 1)
        return out[:, 0], out[:, 1]


class AttitudeSteps(_Events):
    def __init__(
        self,
        rng: np.random.Generator,
        every_s: float = 3.0,
        min_arcsec: float = 21.0,
        max_arcsec: float = 63.0,
        rise_ms: float = 10.0,
        first_s: float = 1.0,
    ) -> None:
        if not (every_s > 0 and 0 <= min_arcsec <= max_arcsec and rise_ms > 0):
            raise ValueError("attitude_steps needs every_s > 0, 0 <= min_arcsec <= max_arcsec, "
                             "rise_ms > 0")  # fmt: skip
        if rise_ms / 1e3 >= 0.5 * every_s:
            raise ValueError("attitude_steps: rise_ms must be well under every_s (half at most)")
        super().__init__(rng, first_s)
        self.every, self.lo, self.hi, self.rise = every_s, min_arcsec, max_arcsec, rise_ms / 1e3
        self.d = np.zeros((0, 2))  # each step's displacement

    def _draw_one(self) -> tuple[np.ndarray, float]:
        d = self.rng.uniform(self.lo, self.hi) * self._heading()
        self.d = np.vstack([self.d, d])
        return d, self.next_s + self.rng.uniform(0.5, 1.5) * self.every

    def _at(self, t: np.ndarray, last: np.ndarray) -> np.ndarray:
        out = self.before[last + 1]  # all the steps begun by t complete ...
        on = last >= 0
        f = np.clip((t[on] - self.start[last[on]]) / self.rise, 0.0, 1.0)
        shape = 0.5 - 0.5 * np.cos(math.pi * f)  # ... but the newest one, maybe under way
        out[on] -= self.d[last[on]] * (1.0 - shape)[:, None]
        return out


class Slews(_Events):
    def __init__(
        self,
        rng: np.random.Generator,
        hold_min_s: float = 1.0,
        hold_max_s: float = 3.0,
        slew_min_s: float = 0.5,
        slew_max_s: float = 2.0,
        speed_min_arcsec_s: float = 211.0,
        speed_max_arcsec_s: float = 633.0,
        ramp_s: float = 0.1,
    ) -> None:
        if not (0 < hold_min_s <= hold_max_s and 0 < slew_min_s <= slew_max_s):
            raise ValueError(
                "slews needs 0 < hold_min_s <= hold_max_s, 0 < slew_min_s <= slew_max_s"
            )
        if not (0 <= speed_min_arcsec_s <= speed_max_arcsec_s and 0 < 2 * ramp_s <= slew_min_s):
            raise ValueError("slews needs 0 <= speed_min <= speed_max and 2 ramp_s <= slew_min_s")
        super().__init__(rng, rng.uniform(hold_min_s, hold_max_s))
        self.hold = (hold_min_s, hold_max_s)
        self.slew = (slew_min_s, slew_max_s)
        self.speed = (speed_min_arcsec_s, speed_max_arcsec_s)
        self.ramp = ramp_s
        self.dur, self.v = np.zeros(0), np.zeros((0, 2))  # each slew's duration, velocity

    def _draw_one(self) -> tuple[np.ndarray, float]:
        dur = self.rng.uniform(*self.slew)
        v = self.rng.uniform(*self.speed) * self._heading()
        self.dur, self.v = np.append(self.dur, dur), np.vstack([self.v, v])
        return v * (dur - self.ramp), self.next_s + dur + self.rng.uniform(*self.hold)

    def _at(self, t: np.ndarray, k: np.ndarray) -> np.ndarray:
        out = np.zeros((t.size, 2))
        on = k >= 0
        kk = k[on]
        tau = np.minimum(t[on] - self.start[kk], self.dur[kk])
        d, r = self.dur[kk], self.ramp
        dist = np.where(  # distance along a trapezoidal velocity profile of unit speed
            tau < r,
            tau**2 / (2 * r),
            np.where(tau < d - r, tau - r / 2, (d - r) - (d - tau) ** 2 / (2 * r)),
        )
        out[on] = self.before[kk] + self.v[kk] * dist[:, None]
        return out
