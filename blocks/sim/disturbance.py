"""Pointing disturbances: the drift of the star field on the sensor, in arcsec, over time.

A disturbance is a sum of components, each a small object with ``sample(t_s) -> (x, y)``
evaluated on increasing times. The paper's trajectories (Table 3) start at the origin:

- ``linear``: constant speed (18 arcsec/s) along ``angle_deg``;
- ``square``: a square of side 360 arcsec, one lap in 20 s (+x, +y, -x, -y);
- ``circle``: radius 180 arcsec, one lap in 45 s, starting at the origin.

Others: ``jitter`` (white Gaussian per axis, redrawn at ``rate_hz``, not accumulating: the
paper's noise levels, NOTES.md), ``sine`` (reaction-wheel harmonics, whose speeds may
drift), ``random_walk`` (ADCS drift), ``step``, and the manoeuvres ``attitude_steps`` and
``slews`` (blocks/sim/manoeuvres.py). Everything but jitter is the *nominal* motion.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ultrafine.blocks.sim.manoeuvres import AttitudeSteps, Slews

PAPER_JITTER_ARCSEC_PER_LEVEL = 84.4 / 1e-6  # NOTES.md: level L -> 84.4 * L / 1e-6 arcsec
PAPER_JITTER_RATE_HZ = 100.0


def paper_jitter_sigma_arcsec(level: float) -> float:
    """Per-axis jitter of a paper noise level (1e-9 -> 0.084", 1e-6 -> 84.4")."""
    return PAPER_JITTER_ARCSEC_PER_LEVEL * level


class Linear:
    def __init__(self, speed_arcsec_s: float = 18.0, angle_deg: float = 45.0) -> None:
        a = math.radians(angle_deg)
        self.vx, self.vy = speed_arcsec_s * math.cos(a), speed_arcsec_s * math.sin(a)

    def sample(self, t: np.ndarray):
        return self.vx * t, self.vy * t


class Square:
    def __init__(self, side_arcsec: float = 360.0, period_s: float = 20.0) -> None:
        self.side, self.period = side_arcsec, period_s

    def sample(self, t: np.ndarray):
        u = np.mod(t, self.period) / self.period * 4.0  # 0..4 along the four sides
        leg = np.floor(u)
        f = (u - leg) * self.side
        s = self.side
        x = np.select([leg == 0, leg == 1, leg == 2], [f, s, s - f], 0.0)
        y = np.select([leg == 0, leg == 1, leg == 2], [0.0, f, s], s - f)
        return x, y


class Circle:
    def __init__(self, radius_arcsec: float = 180.0, period_s: float = 45.0) -> None:
        self.r, self.w = radius_arcsec, 2 * math.pi / period_s

    def sample(self, t: np.ndarray):
        return self.r * (np.cos(self.w * t) - 1.0), self.r * np.sin(self.w * t)


class Sine:
    """A sinusoid; a reaction-wheel harmonic when ``wheel`` (the ADCS reports its speed):
    ``freq_hz`` at t = 0, changing by ``drift_hz_s`` each second (a wheel spinning up or
    down; its phase is the integral of its frequency)."""

    def __init__(
        self,
        freq_hz: float,
        amplitude_x_arcsec: float = 0.0,
        amplitude_y_arcsec: float = 0.0,
        phase_x_deg: float = 0.0,
        phase_y_deg: float = 90.0,
        drift_hz_s: float = 0.0,
        wheel: bool = False,
    ) -> None:
        self.f0, self.drift, self.wheel = freq_hz, drift_hz_s, bool(wheel)
        self.w = 2 * math.pi * freq_hz
        self.ax, self.ay = amplitude_x_arcsec, amplitude_y_arcsec
        self.px, self.py = math.radians(phase_x_deg), math.radians(phase_y_deg)

    def freq_hz(self, t_s: float) -> float:
        """The frequency at ``t_s``: what the wheel's tachometer reads."""
        return self.f0 + self.drift * t_s

    def sample(self, t: np.ndarray):
        wt = self.w * t if not self.drift else 2 * math.pi * (self.f0 + 0.5 * self.drift * t) * t
        return self.ax * np.sin(wt + self.px), self.ay * np.sin(wt + self.py)


class Step:
    def __init__(self, t_s: float, x_arcsec: float = 0.0, y_arcsec: float = 0.0) -> None:
        self.t, self.x, self.y = t_s, x_arcsec, y_arcsec

    def sample(self, t: np.ndarray):
        on = (t >= self.t).astype(float)
        return self.x * on, self.y * on

    def jumps_us(self, t0_us: int, t1_us: int) -> np.ndarray:
        at = int(np.ceil(self.t * 1e6 - 1e-6))
        return np.array([at] if t0_us < at <= t1_us else [], dtype=np.int64)


class _Binned:
    """Values drawn per time bin of 1/rate_hz, generated lazily in time order. Only the
    last ``KEEP_S`` seconds before the earliest time asked for are kept (a long run held
    every value since 0: 1.6 kB/s per component, and its doublings made the allocator
    keep tens of MB: the 2-hour soak, docs/faults.md); asking for older times is an
    error. The values drawn are the same either way."""

    KEEP_S = 60.0

    def __init__(self, rate_hz: float, rng: np.random.Generator) -> None:
        self.rate, self.rng = rate_hz, rng
        self.values = np.zeros((0, 2))
        self.n = 0  # bins drawn
        self.base = 0  # the bin values[0] holds

    def _draw(self, n: int) -> np.ndarray:
        raise NotImplementedError

    def _last(self) -> np.ndarray:
        return self.values[self.n - 1 - self.base] if self.n else np.zeros(2)

    def sample(self, t: np.ndarray):
        bins = np.maximum(np.floor(np.asarray(t) * self.rate).astype(np.int64), 0)
        if bins.size and int(bins.min()) < self.base:
            raise ValueError(
                f"jitter asked for t = {bins.min() / self.rate:.3f} s, older than the "
                f"{self.KEEP_S:.0f} s it keeps (from {self.base / self.rate:.3f} s)"
            )
        need = int(bins.max()) + 1 if bins.size else 0
        if need > self.n:
            if need - self.base > len(self.values):  # grow, dropping what is too old
                keep = int(self.KEEP_S * self.rate)
                start = max(self.base, min(int(bins.min()), self.n) - keep)
                grown = np.zeros((max(need - start, 2 * (self.n - start), 16), 2))
                grown[: self.n - start] = self.values[start - self.base : self.n - self.base]
                self.values, self.base = grown, start
            self.values[self.n - self.base : need - self.base] = self._draw(need - self.n)
            self.n = need
        v = self.values[bins - self.base]
        return v[:, 0], v[:, 1]

    def jumps_us(self, t0_us: int, t1_us: int) -> np.ndarray:
        """The first whole us of each bin that starts in (t0, t1]: where the value jumps."""
        k = np.arange(np.floor(t0_us * self.rate / 1e6) + 1, np.floor(t1_us * self.rate / 1e6) + 1)
        return np.ceil(k * 1e6 / self.rate - 1e-6).astype(np.int64)


class Jitter(_Binned):
    def __init__(self, sigma_arcsec: float, rate_hz: float, rng: np.random.Generator) -> None:
        super().__init__(rate_hz, rng)
        self.sigma = sigma_arcsec

    def _draw(self, n: int) -> np.ndarray:
        return self.rng.normal(0.0, self.sigma, (n, 2))


class RandomWalk(_Binned):
    def __init__(
        self, sigma_arcsec_per_sqrt_s: float, rate_hz: float, rng: np.random.Generator
    ) -> None:
        super().__init__(rate_hz, rng)
        self.step_sigma = sigma_arcsec_per_sqrt_s / math.sqrt(rate_hz)

    def _draw(self, n: int) -> np.ndarray:
        return self._last() + np.cumsum(self.rng.normal(0.0, self.step_sigma, (n, 2)), axis=0)


KINDS = {
    "linear": Linear,
    "square": Square,
    "circle": Circle,
    "sine": Sine,
    "step": Step,
    "jitter": Jitter,
    "random_walk": RandomWalk,
    "attitude_steps": AttitudeSteps,
    "slews": Slews,
}
RANDOM_KINDS = ("jitter", "random_walk", "attitude_steps", "slews")


def build_component(spec: dict[str, Any], rng: np.random.Generator):
    """One component from its mapping, e.g. ``{kind: sine, freq_hz: 80, amplitude_x_arcsec: 2}``."""
    spec = dict(spec)
    kind = spec.pop("kind", None)
    if kind not in KINDS:
        raise ValueError(f"disturbance kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if kind in RANDOM_KINDS:
        spec["rng"] = rng
    try:
        return KINDS[kind](**spec)
    except TypeError as exc:
        raise ValueError(f"disturbance {kind}: {exc}") from None


class Disturbance:
    """Sum of nominal components plus jitter components."""

    def __init__(self, nominal: list, jitter: list) -> None:
        self.nominal, self.jitter = nominal, jitter

    def jumps_us(self, t0_us: int, t1_us: int) -> np.ndarray:
        """Times in (t0, t1] where the drift is discontinuous (jitter redraws, steps)."""
        parts = [
            c.jumps_us(t0_us, t1_us) for c in self.nominal + self.jitter if hasattr(c, "jumps_us")
        ]
        return np.unique(np.concatenate(parts)) if parts else np.zeros(0, np.int64)

    def sample(self, t_s: np.ndarray):
        """(x, y, nominal_x, nominal_y) in arcsec at times ``t_s`` (increasing)."""
        t_s = np.asarray(t_s, dtype=float)
        nx, ny = np.zeros_like(t_s), np.zeros_like(t_s)
        for c in self.nominal:
            dx, dy = c.sample(t_s)
            nx, ny = nx + dx, ny + dy
        x, y = nx.copy(), ny.copy()
        for c in self.jitter:
            dx, dy = c.sample(t_s)
            x, y = x + dx, y + dy
        return x, y, nx, ny


def make_disturbance(
    trajectory: str,
    noise_level: float,
    jitter_arcsec: float,
    jitter_rate_hz: float,
    components: list[dict],
    rng: np.random.Generator,
) -> Disturbance:
    """The paper's presets (trajectory, noise level) plus direct jitter and extra components."""
    nominal, jitter = [], []
    if trajectory != "none":
        nominal.append(KINDS[trajectory]())
    if noise_level > 0:
        jitter.append(Jitter(paper_jitter_sigma_arcsec(noise_level), PAPER_JITTER_RATE_HZ, rng))
    if jitter_arcsec > 0:
        jitter.append(Jitter(jitter_arcsec, jitter_rate_hz, rng))
    for spec in components:
        comp = build_component(spec, rng)
        (jitter if isinstance(comp, Jitter) else nominal).append(comp)
    return Disturbance(nominal, jitter)
