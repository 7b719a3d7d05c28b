"""The stage dither: a small known circular motion that keeps a stabilised star field
making events (an event camera sees change only), for PointingPid.

Fixed, it costs its radius / sqrt(2) per axis of the true residual all the time. Adaptive,
its radius follows the estimates: it grows while they are starved (no valid estimate, or
fewer than STARVED_FRACTION of the map's stars found in the window: a field held so still,
or so faint, that its stars stop firing) and shrinks with time constant ``tau_s`` while
they are fed, towards zero where the field's own motion makes events enough. The estimator
takes the stage's motion out of what it sees (``stage_window_ms``), so a changing radius
does not bias the estimates.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

STARVED_FRACTION = 0.5  # fewer of the map's stars found than this: starved
GROW = 2.0  # a starved estimate doubles the radius...
START_FRACTION = 1 / 8  # ...from at least this fraction of the most


@dataclasses.dataclass
class Dither:
    """A circular dither of at most ``radius_um`` at ``freq_hz``; ``adaptive``: its radius
    follows the estimates (see the module's docstring), else it is always ``radius_um``."""

    radius_um: float
    freq_hz: float
    adaptive: bool = False
    tau_s: float = 1.0
    now_um: float = dataclasses.field(init=False)  # the radius now
    _t_us: int | None = dataclasses.field(init=False, default=None)

    def __post_init__(self) -> None:
        self.now_um = 0.0 if self.adaptive else self.radius_um

    @property
    def on(self) -> bool:
        """Whether it moves the stage at all now."""
        return self.now_um > 0

    def offset_um(self, t_us: int) -> np.ndarray:
        """The dither's stage offset (um) at graph time ``t_us``."""
        phase = 2 * math.pi * self.freq_hz * t_us / 1e6
        return self.now_um * np.array([math.cos(phase), math.sin(phase)])

    def observe(self, valid: bool, found: int, map_stars: int, t_us: int) -> None:
        """An estimate at ``t_us``: ``found`` of the map's ``map_stars`` stars in its window."""
        if not self.adaptive or self.radius_um <= 0:
            return
        dt_s = 0.0 if self._t_us is None else max(t_us - self._t_us, 0) / 1e6
        self._t_us = t_us
        if not valid or found < STARVED_FRACTION * map_stars:
            self.now_um = min(max(GROW * self.now_um, START_FRACTION * self.radius_um),
                              self.radius_um)  # fmt: skip
        else:
            self.now_um *= math.exp(-dt_s / self.tau_s)
            if self.now_um < 1e-3 * self.radius_um:
                self.now_um = 0.0
