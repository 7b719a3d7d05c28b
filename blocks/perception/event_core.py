"""The event-driven star tracker's state and per-tick logic (the per-event loop is compiled,
in ``event_kernels.py``).

Each tick hands the events that are new since the last one to :meth:`TrackerCore.tick`:

* every event updates the translation at its own time (an asynchronous Kalman filter,
  constant velocity, one update per event assigned to a confirmed map star), so the estimate
  is the field's position at the newest event, not the mean of a window;
* events of no star accumulate in a motion-compensated grid over the last ``memory_ms``;
  a patch that stands out of the background and of its surroundings becomes a star on
  probation, confirmed after ``confirm_events`` events (its map position is their mean);
* an attitude step (``event_steps.py``: free events jumping above their mean, or the
  stars' own events silent) is voted for by the newest events against the map; the
  filter restarts at the new translation, and the old place's events are ignored for a
  while: no overshoot;
* stars silent for ``drop_ms`` or off the sensor leave the map.

Work per tick is proportional to the new events (plus the free events leaving the grid,
each once), never to the sensor's pixels or to a window's length.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ultrafine.blocks.perception import event_kernels as k
from ultrafine.blocks.perception import event_tick_kernels as tk
from ultrafine.blocks.perception.event_map import CONFIRMED, PROBATION, StarMap
from ultrafine.blocks.perception.event_rings import FreeRing, OnRing, pow2
from ultrafine.blocks.perception.event_steps import MATCH_EVENTS, StepWatch, VelocityHistory
from ultrafine.blocks.sensor import SENSOR

VALID_US = 100_000  # an estimate is valid while min_stars stars were seen this recently
DROP_US = 20_000
BIAS_EVENTS = 200  # the events a tick's innovation bias is judged on, at most
GHOST_US = 400_000  # after a step, events nearer the old place are ignored this long
SETTLE_US = 400_000  # ... and the field is taken to hold (unless the events say it moves)
P11_MOVING = 1.0e3  # the velocity's variance (px/s)^2 of the hypothesis that it moves
# a step's own events reach the filter for a tick or two before the step is found, and pull
# its velocity along (10 px/s on a 6 px step, which then carried the estimate 0.7 px past
# the new place): the restarted filter takes the velocity it had this long before
PRE_STEP_US = 50_000
# after the stars fall silent in dense background noise, a step is matched on the events
# in patches this many standard deviations above the noise's
DENSE_SIGMA = 3.0
# a field faster than this before a step was moving, not holding (event_tick_kernels._compare)
MOVED_PX_S = 20.0
COAST_US = 400_000  # stars silent this long: the velocity is forgotten (_stop_coasting)
FLASH_US = 100_000  # a flash is over within this (a longer one is the scene's new level)


@dataclasses.dataclass(frozen=True)
class CoreSettings:
    """What the tracker block's parameters set (see ``event_star_tracker.py``)."""

    width: int = SENSOR.width_px
    height: int = SENSOR.height_px
    gate_px: float = 5.0
    q_px2_s3: float = 20.0
    q_max_px2_s3: float = 2.0e3
    memory_ms: float = 100.0
    velocity_tau_ms: float = 5000.0
    confirm_events: int = 20
    drop_ms: float = 1000.0
    min_stars: int = 3
    search_px: float = 200.0
    edge_margin_px: float = 5.0
    hot_min_rate_hz: float = 20.0
    hot_ratio: float = 8.0
    max_stars: int = 60


@dataclasses.dataclass
class TickResult:
    """What one tick found: the translation at ``t_us``, and how it got there."""

    t_us: int
    valid: bool
    x_px: float
    y_px: float
    vx_px_s: float
    vy_px_s: float
    cov: np.ndarray  # 4 x 4, [x y vx vy]
    stars_seen: int  # confirmed stars with events this tick
    map_stars: int
    assigned: int  # events that updated the translation
    free: int
    jumped: bool


class TrackerCore:
    """State of the event-driven tracker; :meth:`tick` consumes events in time order."""

    def __init__(self, s: CoreSettings, origin_after_us: int = 0) -> None:
        self.s = s
        self.origin_after_us = origin_after_us
        n = s.width * s.height
        self.hot = np.zeros(n, np.uint32)
        self.epoch_us = 250_000
        self.hot_min = max(int(round(s.hot_min_rate_hz * 1.5 * self.epoch_us / 1e6)), 4)
        self.map = StarMap(s.width, s.height, s.gate_px)
        self.free = FreeRing()
        self.ons = OnRing()
        self.kf = np.zeros(k.KF_SIZE)
        self.kf[k.TAU] = s.velocity_tau_ms / 1000
        self.kf[k.QS] = 1.0
        self.kf[k.GATE2], self.kf[k.MARGIN] = s.gate_px**2, s.edge_margin_px
        self.kf[k.Q] = s.q_px2_s3
        self.kf[k.R_RATE] = 0.002
        self._restart_filter(np.zeros(2), 1.0, 0)
        self.kf[k.R] = 1.0
        self.ctr = np.zeros(10, np.int64)
        self._q_top = s.q_max_px2_s3 / s.q_px2_s3  # the most process noise, in floors
        self.free_rate = 0.0  # free events per us, over the grid's memory
        self.event_rate = 0.0  # events per us, a running mean over the ticks with events
        self._rated = 0  # ticks the rate was learnt from (since it was last learnt afresh)
        self._flash_since_us: int | None = None  # when the flash now going on began
        self.ticks = 0
        self.last_t = 0
        self.origin_t_us = None
        self._origin_tick = 0  # the tick the origin was taken in
        self.origin_window_us = (0, 0)
        self._next_drop_us = 0
        self.jumps = 0
        self.steps = StepWatch(s.search_px, s.min_stars, s.memory_ms)
        self.stage_px = np.zeros(2)  # the stage's image shift now (closed loop)
        # the stage moved within the sensor's lag: its own move, seen late by some pixels,
        # would look like a step; none is looked for then
        self.stage_moved = False
        self._zeros = np.zeros(0)
        self._velocities = VelocityHistory()

    # -- the tick -----------------------------------------------------------------------
    def tick(self, x, y, p, t, t_end_us: int, shx=None, shy=None) -> TickResult:
        """Consume the events (x, y, polarity, t: time order) that arrived up to ``t_end_us``;
        ``shx``, ``shy``: the stage's image shift (px) at each event's time, if it moves
        (``stage_px`` is then its shift at ``t_end_us``: where the map is on the sensor)."""
        s, n = self.s, len(t)
        if shx is None:
            shx = shy = self._no_shift(n)
        span = max(t_end_us - self.last_t, 1)
        flash = self._flash(n, span, t_end_us)
        self.ticks += 1
        self.last_t = t_end_us
        self.free.ensure(self.ctr, n)
        m = self.map
        memory_us = int(s.memory_ms * 1000)
        background = self._patch_background()
        spawn_min = max(12.0, background + 6.0 * math.sqrt(background))
        confirmed, probation = tk.run_tick(
            x, y, p, t, t_end_us, t_end_us - memory_us, s.width, s.height, not flash,
            shx, shy, self.hot, self.epoch_us, self.hot_min, s.hot_ratio, self.kf, self.ctr,
            *m.loop_arrays(), *self.free.arrays(), m.cand, m.cand_mark, spawn_min, self.ons.x,
            self.ons.y, self.ons.t, self._q_top, BIAS_EVENTS)  # fmt: skip
        in_ring = int(self.ctr[k.FREE_HEAD] - self.ctr[k.FREE_TAIL])
        self.free_rate = in_ring / memory_us
        jumped = False
        if not flash:
            tracking = self.origin_t_us is not None and confirmed > 0
            jumped = self._check_jump(int(self.ctr[k.N_ASSIGNED]), tracking, t_end_us, span)
            # no new stars while the map's stars are silent: after a step, stars born where
            # the field went would anchor the map there, at the old translation
            ghosts = t_end_us < self.kf[k.G_UNTIL]  # the old place's events are no new stars
            if not jumped and not (self.steps.watching or ghosts) and self.ctr[k.N_CAND]:
                probation += self._spawn(background)
            self._review(t_end_us, confirm=not self.steps.watching, on_probation=probation)
            if not jumped and self.steps.silent_us >= COAST_US:
                self._stop_coasting()
        recent_us = t_end_us - max(3 * span, VALID_US)
        seen, recent = tk.count_seen(m.star_state, m.star_tick, m.star_last, recent_us)
        valid = not self.acquiring and recent >= s.min_stars
        kf = self.kf
        if not jumped:
            self._velocities.add(t_end_us, kf[k.VX], kf[k.VY])
        return TickResult(t_end_us, bool(valid), kf[k.TX], kf[k.TY], kf[k.VX], kf[k.VY],
                          _cov4(kf), seen, m.used(), int(self.ctr[k.N_UPDATES]),
                          int(self.ctr[k.N_FREE]), jumped)  # fmt: skip

    def _flash(self, n: int, span: int, t_end_us: int) -> bool:
        """Whether a tick's events are a flash (they light the whole sensor at once: counted,
        not used), against the event rate learnt from the ticks that had events. Silence
        teaches no rate: after 3 s of empty windows (a recording that starts late) the rate
        was 0 and every tick after it a flash, forever. A flash that lasts FLASH_US is the
        scene's new level, and the rate is learnt again."""
        if self._rated > 10 and n > 20 * self.event_rate * span + 200:
            if self._flash_since_us is None:
                self._flash_since_us = t_end_us - span
            if t_end_us - self._flash_since_us <= FLASH_US:
                return True
            self._rated = 0  # no flash lasts this long
        self._flash_since_us = None
        if n:
            a = max(0.02, 1.0 / (self._rated + 1))
            self.event_rate = (1 - a) * self.event_rate + a * n / span
            self._rated += 1
        return False

    # -- the filter ---------------------------------------------------------------------
    def _restart_filter(self, t_px: np.ndarray, pos_var: float, t_us: int) -> None:
        kf = self.kf
        kf[k.TX], kf[k.TY], kf[k.VX], kf[k.VY] = t_px[0], t_px[1], 0.0, 0.0
        kf[k.P00], kf[k.P01], kf[k.P11], kf[k.T_KF] = pos_var, 0.0, 100.0, t_us

    @property
    def gate_px(self) -> float:
        return math.sqrt(self.kf[k.GATE2])

    # -- map upkeep -----------------------------------------------------------------------
    def _spawn(self, background: float) -> int:
        """Stars born where free events stand out of the background and their surroundings;
        returns how many."""
        room = self.s.max_stars - self.map.used()
        return self.map.spawn(int(self.ctr[k.N_CAND]), room, self._on_sensor(),
                              self.s.edge_margin_px, background, self.kf[k.T_KF])  # fmt: skip

    def _review(self, t_us: int, confirm: bool, on_probation: int) -> None:
        """Probation stars (``on_probation`` of them) move to their events' mean, and are
        confirmed after enough of them; silent stars and stars off the sensor leave."""
        s, m = self.s, self.map
        m.refine(s.confirm_events)
        if not on_probation:  # nothing to fit, confirm or take the origin from
            return self._drop(t_us)
        probation = np.flatnonzero(m.star_state == PROBATION)
        # before the origin the filter stands still: a star moves in map coordinates too,
        # and goes to its fit; after it, to its events' mean
        fits = m.fit_probation(t_us, to_fit=self.origin_t_us is None)
        ready = probation[m.star_n[probation] >= s.confirm_events]
        if not confirm:
            ready = ready[:0]
        if self.origin_t_us is None:
            if t_us < self.origin_after_us or ready.size < s.min_stars:
                return self._drop(t_us)
            self._take_origin(ready, fits, t_us)
        m.confirm(ready)
        self._drop(t_us)

    def _take_origin(self, ready: np.ndarray, fits: np.ndarray, t_us: int) -> None:
        """The map's origin: the ready stars where they were at their events' mean time
        t0 (each star's mean, moved along the stars' common fitted velocity by the little
        its own mean time differs from t0), and the filter started at ``t_us`` where that
        velocity has taken the field since (a prediction the events then correct; an error
        in the map itself would stay). Stars not yet ready start their probation again."""
        m = self.map
        w, vel = fits[ready, 4], fits[ready, 2:4]
        common = (w[:, None] * vel).sum(axis=0) / w.sum() if w.sum() > 0 else np.zeros(2)
        n = m.star_n[ready].astype(np.float64)
        t_bar = m.star_t0[ready] + 1e6 * m.star_sum[ready, 2] / n  # us
        t0 = float((n * t_bar).sum() / n.sum())
        for j, tb in zip(ready, t_bar, strict=True):
            m.move(j, m.star_sum[j, :2] / m.star_n[j] + common * (t0 - tb) / 1e6)
        self.origin_t_us = int(round(t0))
        self._origin_tick = self.ticks
        m.star_anchor[ready] = True
        # the map stands for the field at t0, measured over the stars' probations: the
        # window centred on t0 as long as the earliest probation began before it
        half = max(t0 - float(m.star_t0[ready].min()), 0.0)
        self.origin_window_us = (int(round(t0 - half)), int(round(t0 + half)))
        # the velocity is left to the filter: within a window an event's time says little
        # of where its star was (a dim pixel fires tens of ms late, at random), so the
        # stars' own fits underestimate it several times over
        self._restart_filter(np.zeros(2), 0.05, int(round(t0)))
        self.kf[k.P11] = 1e3
        k.predict(self.kf, t_us)
        m.restart_probation(np.setdiff1d(np.flatnonzero(m.star_state == PROBATION), ready), t_us)

    def _drop(self, t_us: int) -> None:
        """Silent stars and stars off the sensor leave the map (looked at every DROP_US: a
        star off the sensor has no events to steer with anyway)."""
        if t_us < self._next_drop_us:
            return
        self._next_drop_us = t_us + DROP_US
        self.map.drop(t_us, self._on_sensor(), int(self.s.drop_ms * 1000))

    @property
    def acquiring(self) -> bool:
        """No estimate yet: no map origin, or only just taken. The filter starts at the
        origin's time, and the field has moved on since (9 px at 40 px/s): the next tick's
        events bring it to where the field is now."""
        return self.origin_t_us is None or self.ticks <= self._origin_tick

    @property
    def event_spread_px(self) -> float:
        """RMS distance of a star's events from it, per axis (the measurement noise)."""
        return math.sqrt(self.kf[k.R])

    @property
    def outside_events(self) -> int:
        """Events off the sensor the stream declares (dropped), since the start."""
        return int(self.ctr[k.N_OUTSIDE])

    @property
    def hot_events(self) -> int:
        """Events dropped as a hot pixel's, since the start."""
        return int(self.ctr[k.N_HOT])

    def map_on_sensor(self) -> tuple[np.ndarray, np.ndarray]:
        """The map stars where they are on the sensor now, and which saw events this tick."""
        return self.map.on_sensor(self._on_sensor())

    def _on_sensor(self) -> np.ndarray:
        """The translation from map to sensor now: the field's, plus the stage's shift."""
        return self._field_px() + self.stage_px

    def _field_px(self) -> np.ndarray:
        """The filter's translation now (a copy)."""
        return self.kf[k.TX : k.TY + 1].copy()

    def _no_shift(self, n: int) -> np.ndarray:
        if self._zeros.size < n:
            self._zeros = np.zeros(pow2(n))
        return self._zeros[:n]

    # -- attitude steps -------------------------------------------------------------------
    def _check_jump(self, assigned: int, tracking: bool, t_us: int, span_us: int) -> bool:
        """An attitude step (``event_steps.py``): the filter restarts where the field went,
        its velocity and the velocity's variance kept (a step's motion is over; a
        harmonic's goes on) and its position open; for GHOST_US the old place's events are
        ignored."""
        back_us = self.steps.look(self.ticks, int(self.ctr[k.N_FREE]), assigned, tracking,
                                  t_us, span_us)  # fmt: skip
        if back_us is None or self.stage_moved:
            return False
        if back_us == 0:
            x, y = self.ons.since(self.ctr, t_us - 10_000, MATCH_EVENTS)
        else:
            x, y = self._silent_events(t_us - back_us)
        if x.size < 8:
            return False
        idx = np.flatnonzero(self.map.star_state == CONFIRMED)
        idx = idx[np.argsort(-self.map.star_err_n[idx], kind="stable")]  # the busiest first
        stars = self.map.star_m[idx] + self._field_px()
        field = self._field_px() if back_us == 0 else None  # a burst: it may be jitter
        jump = self.steps.vote(x, y, stars, max(2.0, 0.5 * self.gate_px), t_us, field)
        if jump is None:
            return False
        self.kf[k.GX], self.kf[k.GY] = self.kf[k.TX], self.kf[k.TY]
        self.kf[k.G_UNTIL] = t_us + GHOST_US
        v_now, p11 = self.kf[[k.VX, k.VY]].copy(), self.kf[k.P11]
        self._restart_filter(self._field_px() + jump.t, 1.0, t_us)
        kf = self.kf
        # two hypotheses while it settles (event_tick_kernels._compare): the field holds, at
        # its velocity from before the step (how well it is known kept: opened up, the
        # velocity took in the step's own late events and carried the estimate a pixel off
        # 50-300 ms later), held; or it moves on (a slew the step only caught up with), at
        # the velocity it has now, learnt afresh
        kf[k.P11] = p11
        kf[k.ALT : k.ALT + k.N_KF] = kf[: k.N_KF]
        alt = kf[k.ALT : k.ALT + k.N_KF]
        alt[k.VX], alt[k.VY], alt[k.P11] = v_now[0], v_now[1], max(p11, P11_MOVING)
        alt[k.V_UNTIL] = 0.0  # its velocity is learnt
        kf[k.VX : k.VY + 1] = self._velocities.before(t_us - PRE_STEP_US, v_now)
        kf[k.A_MOVED] = float(math.hypot(kf[k.VX], kf[k.VY]) > MOVED_PX_S)
        kf[k.S_UNTIL] = kf[k.V_UNTIL] = t_us + SETTLE_US
        kf[k.A_SX : k.A_ALIVE] = 0.0
        kf[k.A_TICKS], kf[k.A_ALIVE] = -1.0, 1.0
        self._clear_free()
        self.jumps += 1
        return True

    def _silent_events(self, since_us: int) -> tuple[np.ndarray, np.ndarray]:
        """The free ON events to match a step on after the stars fell silent at
        ``since_us``. All of them where there are few; where background noise fills the
        stretch (MATCH_EVENTS of them would be a few ms of noise alone), only those in
        patches that stand out of it: where the stars' events land after a step."""
        x, y = self.free.since(self.ctr, since_us, on_only=True, most=MATCH_EVENTS)
        if x.size < MATCH_EVENTS:
            return x, y
        m, bg = self.map, self._patch_background()
        grid_of = (m.grid, m.mask_x, m.mask_y, m.grid_w)
        least = bg + DENSE_SIGMA * math.sqrt(bg) + 2
        dense = self.free.dense_since(self.ctr, since_us, grid_of, least, MATCH_EVENTS)
        return dense if dense[0].size >= 8 else (x, y)

    def _patch_background(self) -> float:
        """The free events a 3 x 3 patch of grid cells holds from background alone: the
        free events' density over the grid's memory."""
        return 9 * self.free_rate * self.s.memory_ms * 1000 / self.map.cells_on_sensor()

    def _stop_coasting(self) -> None:
        """The stars have been silent for COAST_US: the field's motion is not seen, and
        the velocity, which no event confirms, would carry the estimate away for good (a
        sway of 15 px at 5 Hz, lost, coasted 700 px off in 2 s at 300 px/s): it is
        forgotten, so that the field stays within a step's search of the estimate and the
        velocity is learnt afresh once the stars are found again."""
        self.kf[k.VX] = self.kf[k.VY] = 0.0  # how well it is known kept: opened, a quiet
        # hold's few events moved it (slews-s4: RMSE 0.62 -> 0.68 px)

    def _clear_free(self) -> None:
        self.free.expire(self.ctr, self.map.grid, np.iinfo(np.int64).max)


def _cov4(kf: np.ndarray) -> np.ndarray:
    c = np.zeros((4, 4))
    for a, b in ((0, 2), (1, 3)):
        c[a, a], c[a, b], c[b, a], c[b, b] = kf[k.P00], kf[k.P01], kf[k.P01], kf[k.P11]
    return c
