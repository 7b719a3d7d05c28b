"""The event tracker's star map (``event_core.py``): its stars, the wrapped grids that name
the star an event falls on and gather the free events, and the map's upkeep (births,
probation fits, refinement, confirmation, leaving).

Positions are map coordinates: a sensor position less the translation. A star is a slot
of the arrays below: state 0 (free slot), 1 (on probation: least-squares sums of its
events) or 2 (confirmed: it steers the filter). The compiled per-event loop
(``event_kernels.process_events``) reads and writes these arrays directly.
"""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.perception import event_kernels as k
from ultrafine.blocks.perception import event_map_kernels as mk
from ultrafine.blocks.perception import event_tick_kernels as tk
from ultrafine.blocks.perception.event_rings import pow2

MAX_STARS = 64
PROBATION, CONFIRMED = k.PROBATION, k.CONFIRMED


class StarMap:
    """The map's arrays and their upkeep, for a sensor of ``width`` x ``height``."""

    def __init__(self, width: int, height: int, gate_px: float) -> None:
        self.width, self.height, self.gate_px = width, height, gate_px
        # wrapped grids a power of two wide and high, beyond the sensor (a few cells more)
        gw, gh = (pow2(n // k.CELL_PX + 8) for n in (width, height))
        self.grid_w, self.mask_x, self.mask_y = gw, gw - 1, gh - 1
        self.grid = np.zeros((gw * gh, 3), np.float32)
        self.star_cell = np.full(gw * gh, -1, np.int16)
        self.star_m = np.zeros((MAX_STARS, 2))
        self.star_state = np.zeros(MAX_STARS, np.int8)  # 0 free slot, 1 probation, 2 confirmed
        # probation: sums of x, y, t, t^2, x t, y t (t in s from the star's birth, star_t0);
        # confirmed: the tick's summed innovations in the first two
        self.star_sum = np.zeros((MAX_STARS, 6))
        self.star_t0 = np.zeros(MAX_STARS, np.int64)
        self.star_n = np.zeros(MAX_STARS, np.int64)
        self._fits = np.zeros((MAX_STARS, 6))  # the probation stars' fits (reused)
        self.star_last = np.zeros(MAX_STARS, np.int64)
        self.star_tick = np.zeros(MAX_STARS, np.int64)
        self.star_err = np.zeros((MAX_STARS, 2))  # confirmed: summed innovations less the mean
        self.star_err_n = np.zeros(MAX_STARS)
        self.star_m0 = np.zeros((MAX_STARS, 2))  # where the star was confirmed
        self.star_anchor = np.zeros(MAX_STARS, bool)  # one of the origin's stars
        self.star_marked = np.zeros((MAX_STARS, 2))  # where its cells were marked
        self.cand = np.zeros((512, 2), np.int64)  # cells where a star may be born
        self.cand_mark = np.zeros(gw * gh, np.bool_)  # ... listed in cand this tick
        self._births = np.zeros((16, 2))  # where stars are born, 16 at most a tick

    def loop_arrays(self) -> tuple:
        """The arrays in the order the compiled loop takes them."""
        return (self.star_cell, self.star_m, self.star_state, self.star_sum, self.star_n,
                self.star_last, self.star_tick, self.star_t0,
                self.grid, self.mask_x, self.mask_y, self.grid_w)  # fmt: skip

    def used(self) -> int:
        """Stars in the map (on probation or confirmed)."""
        return int(np.count_nonzero(self.star_state))

    def cells_on_sensor(self) -> float:
        return self.width * self.height / k.CELL_PX**2

    # -- stars in and out -----------------------------------------------------------------
    def spawn(self, n_cand: int, room: int, to_sensor: np.ndarray, margin_px: float,
              background: float, t_us: float) -> int:  # fmt: skip
        """Stars born (on probation, at ``t_us``) where free events stand out of the
        background and their surroundings; ``to_sensor``: map to sensor translation now.
        Returns how many."""
        if n_cand == 0 or room <= 0:
            return 0
        out = self._births[: min(room, self._births.shape[0])]
        sep2 = (2 * self.gate_px + k.CELL_PX) ** 2
        born = mk.choose_births(self.cand, n_cand, self.grid, self.mask_x, self.mask_y,
                               self.grid_w, self.star_m, self.star_state, *to_sensor,
                               self.width, self.height, margin_px, sep2, background,
                               out)  # fmt: skip
        if born == 0:
            return 0
        for j, (mx, my) in zip(np.flatnonzero(self.star_state == 0), out[:born], strict=False):
            self.star_state[j], self.star_m[j] = PROBATION, (mx, my)
            self.star_sum[j], self.star_n[j], self.star_last[j] = 0.0, 0, t_us
            self.star_t0[j] = t_us
            self.mark(j)
        return born

    def confirm(self, ready: np.ndarray) -> None:
        """Stars on probation that steer the filter from now on."""
        for j in ready:
            self.star_state[j] = CONFIRMED
            self.star_m0[j], self.star_err[j], self.star_err_n[j] = self.star_m[j], 0.0, 0.0
            self.star_sum[j], self.star_n[j] = 0.0, 0

    def restart_probation(self, stars: np.ndarray, t_us: int) -> None:
        """The probation of ``stars`` starts again at ``t_us`` (their sums cleared)."""
        for j in stars:
            self.star_sum[j], self.star_n[j], self.star_t0[j] = 0.0, 0, t_us

    def drop(self, t_us: int, to_sensor: np.ndarray, silent_us: int) -> None:
        """Stars silent for ``silent_us`` or off the sensor leave the map."""
        tk.drop_stars(t_us, silent_us, float(to_sensor[0]), float(to_sensor[1]), self.gate_px,
                      self.width, self.height, self.star_state, self.star_m, self.star_last,
                      self.star_anchor, self.star_cell, self.star_marked, self.mask_x,
                      self.mask_y, self.grid_w)  # fmt: skip

    # -- positions --------------------------------------------------------------------------
    def fit_probation(self, t_us: int, to_fit: bool) -> np.ndarray:
        """The probation stars with 5 events or more, fitted and moved
        (``event_map_kernels.fit_probation``): rows (position at ``t_us``, velocity px/s,
        the velocity's weight, 1 if fitted), one per star slot."""
        mk.fit_probation(self.star_state, self.star_n, self.star_sum, self.star_t0, t_us,
                         to_fit, self.star_m, self.star_marked, self.star_cell, self.gate_px,
                         self.mask_x, self.mask_y, self.grid_w, self._fits)  # fmt: skip
        return self._fits

    def move(self, j: int, pos) -> None:
        """Star ``j`` to map position ``pos`` (its gate's cells follow)."""
        self.star_m[j] = pos
        mk.remark_star(self.star_cell, j, self.star_m, self.star_marked, self.gate_px,
                       self.mask_x, self.mask_y, self.grid_w)  # fmt: skip

    def refine(self, confirm_events: float) -> None:
        """Confirmed stars move to the mean of their events' offsets from them, less the
        mean offset of the anchors (the stars the origin was taken from, while any is
        seen): what one star keeps showing that the anchors do not is its own map error (a
        star confirmed after 20 events is known to a quarter pixel), while the anchors' mean,
        and so the origin, stays put. Without anchors in view, all stars are the reference."""
        mk.refine_stars(self.star_state, self.star_n, self.star_sum, self.star_anchor,
                       self.star_err, self.star_err_n, self.star_m0, self.star_m,
                       self.star_marked, float(confirm_events), self.star_cell, self.gate_px,
                       self.mask_x, self.mask_y, self.grid_w)  # fmt: skip

    def on_sensor(self, to_sensor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The map stars on the sensor (``to_sensor``: the translation now), and which of
        them saw events this tick."""
        used = np.flatnonzero(self.star_state > 0)
        seen = np.flatnonzero(self.star_tick[used] > 0)
        return self.star_m[used] + to_sensor, seen

    def mark(self, j: int) -> None:
        self.star_marked[j] = self.star_m[j]
        mk.mark_star(self.star_cell, j, *self.star_m[j], self.gate_px, self.mask_x,
                    self.mask_y, self.grid_w, True)  # fmt: skip

    def unmark(self, j: int) -> None:
        mk.mark_star(self.star_cell, j, *self.star_marked[j], self.gate_px,
                    self.mask_x, self.mask_y, self.grid_w, False)  # fmt: skip
