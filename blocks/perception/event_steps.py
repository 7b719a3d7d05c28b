"""Attitude steps in an event stream: when to look for one, and where the field went.

A step (a thruster firing, a slew settling) moves the star field several pixels within
milliseconds. Its signs, tick by tick: the free events (those of no map star) jump above
their running mean, because the step lights the stars' paths; or the map stars' own
events fall silent while free ones go on. Then the newest events vote, pair by pair with
the map's stars, for the translation that puts most of them on stars
(``event_kernels.vote_translation``). A platform that shakes by pixels (white jitter
redrawn every few ms) offers such a candidate every few ticks: the recent candidates then
raise the least step and make a burst's step be found twice in a row (:class:`Candidates`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ultrafine.blocks.perception import event_kernels as k

MATCH_EVENTS = 2000  # a step is matched on the newest events, at most this many,
MATCH_STARS = 15  # against at most this many stars (those with the most events: the same
# steps found on the scenarios as with 30, at half the cost)
MATCH_BIN_PX = 2.0  # the translation votes' bins
BURST_US = 40_000  # after a burst, look for a step this long (it may not be over)
SILENT_EVERY_US = 50_000  # while the stars stay silent, look this often
# silence is judged on time, not ticks (a 500 Hz loop's are 2 ms): a stretch is silent only
# once the stars would have made this many events in it at their usual rate
SILENT_EVENTS = 20
RATE_TAU_US = 100_000  # the stars' usual event rate is a running mean over this long
# A step is rare; a platform shaking by pixels (jitter redrawn every few ms) offers a
# candidate every few ticks. Within SHAKE_US of the newest: CONFIRM_LOOKS candidates make a
# burst's step need two looks AGREE_US apart (other ON events) that agree within AGREE_PX;
# SHAKE_LOOKS make the least step SHAKE_MARGIN times their 90th percentile size (a jitter
# of 2 px per axis: about 10 px, which its candidates pass about once a minute).
SHAKE_US = 1_000_000
CONFIRM_LOOKS, SHAKE_LOOKS = 3, 10
SHAKE_MARGIN = 1.75
AGREE_PX = 2 * MATCH_BIN_PX
AGREE_US = (10_000, 30_000)


class Candidates:
    """The recent candidate steps (time, size): how much the platform shakes."""

    def __init__(self, keep: int = 4 * SHAKE_LOOKS) -> None:
        self.t_us = np.full(keep, np.iinfo(np.int64).min // 2, np.int64)
        self.size_px = np.zeros(keep)
        self.n = 0

    def add(self, t_us: int, size_px: float) -> None:
        i = self.n % self.t_us.size
        self.t_us[i], self.size_px[i] = t_us, size_px
        self.n += 1

    def recent(self, t_us: int) -> np.ndarray:
        """The sizes (px) of the candidates within SHAKE_US before ``t_us``."""
        return self.size_px[self.t_us > t_us - SHAKE_US]

    def least_step_px(self, t_us: int) -> float:
        """A step must stand out of a shaking platform's candidates (0: not shaking)."""
        sizes = self.recent(t_us)
        return SHAKE_MARGIN * percentile_90(sizes) if sizes.size >= SHAKE_LOOKS else 0.0


def percentile_90(values: np.ndarray) -> float:
    """``np.percentile(values, 90)`` to the bit (its linear interpolation), at a hundredth of
    its cost on the few values a step's look has (np.percentile's overhead alone was a
    third of a vote's)."""
    v = sorted(values.tolist())
    at = 0.9 * (len(v) - 1)
    lo = math.floor(at)
    if lo + 1 >= len(v):
        return float(v[-1])
    a, b, t = v[lo], v[lo + 1], at - lo
    return b - (b - a) * (1 - t) if t >= 0.5 else a + (b - a) * t


@dataclasses.dataclass
class Jump:
    """A step found: the translation to add, and the events behind it."""

    t: np.ndarray
    events: int


class StepWatch:
    """The running statistics that say when to look for a step, and the vote."""

    def __init__(self, search_px: float, min_stars: int, memory_ms: float) -> None:
        self.search_px, self.min_stars, self.memory_ms = search_px, min_stars, memory_ms
        self.free_avg = 0.0  # free events per tick, a running mean over the ticks
        self.assigned_rate = 0.0  # events of map stars per us, over the ticks they were seen
        self.silent_us = 0  # how long the map stars have been silent (ticks in a row)
        self.burst_until_us = -1  # look for a step until then, after a burst of free events
        self._last_t_us = 0
        self._hist: np.ndarray | None = None  # the votes' histogram (reused)
        self.candidates = Candidates()
        self._pending: tuple[int, np.ndarray] | None = None  # a burst's first vote: time, place

    def look(self, tick: int, free: int, assigned: int, tracking: bool, t_us: int,
             span_us: int) -> int | None:  # fmt: skip
        """Whether to look for a step this tick (ending at ``t_us``, ``span_us`` long): None,
        0 (a burst: match the ON events of the last 10 ms, where the field is now) or how
        far back (us) to match the free events (the stars have been silent that long)."""
        self._last_t_us = t_us
        burst = self._free_burst(tick, free)
        if not tracking:
            return None
        before_us = self.silent_us
        if assigned < 0.3 * self.assigned_rate * span_us and free > assigned:
            self.silent_us += span_us
        else:
            a = 1.0 - math.exp(-span_us / RATE_TAU_US)
            self.assigned_rate += a * (assigned / max(span_us, 1) - self.assigned_rate)
            self.silent_us = 0
        if burst:
            self.burst_until_us = t_us + BURST_US
        if t_us <= self.burst_until_us:
            return 0
        # a few quiet ticks are chance (stars in a hold fire in bursts, a stabilised field
        # makes few events): silence is a stretch the stars would have filled
        silent = self.assigned_rate * self.silent_us >= SILENT_EVENTS
        if silent and self.silent_us // SILENT_EVERY_US > before_us // SILENT_EVERY_US:
            return min(self.silent_us, int(self.memory_ms * 1000))
        return None

    def _free_burst(self, tick: int, free: int) -> bool:
        """Whether this tick's free events are far above their running mean; the mean
        follows every tick, slowly through a burst (a denser sky is soon the norm)."""
        if tick <= 1:
            self.free_avg = float(free)
        # beyond chance, and a quarter above the mean: a moving field's free events vary
        # more than chance would have them
        burst = free > max(self.free_avg + 5 * math.sqrt(self.free_avg), 1.25 * self.free_avg) + 20
        a = 0.01 if burst else 0.1
        self.free_avg = (1 - a) * self.free_avg + a * free
        return burst

    def vote(self, x: np.ndarray, y: np.ndarray, stars_px: np.ndarray, min_move_px: float,
             t_us: int, field_px: np.ndarray | None = None):  # fmt: skip
        """Where the events (x, y) put the stars (``stars_px``: on the sensor now, busiest
        first): a :class:`Jump` if enough stars agree on a translation at least
        ``min_move_px`` away (more on a shaking platform) that explains clearly more events
        than the stars where they are (a turn or a lag would explain as many), else None.
        ``field_px`` (the filter's translation now) is given for a burst's look: on a
        shaking platform its place must then be found twice, from other events (AGREE_US
        apart), since a step holds while a jitter puts each tick's events elsewhere."""
        x, y, stars_px = x[-MATCH_EVENTS:], y[-MATCH_EVENTS:], stars_px[:MATCH_STARS]
        nb = 2 * int(np.ceil(self.search_px / MATCH_BIN_PX))
        if self._hist is None or self._hist.shape[0] != nb:
            self._hist = np.zeros((nb, nb), np.int32)
        column = np.ascontiguousarray
        dx, dy, events, stars, here = k.vote_translation(
            column(x, np.float64), column(y, np.float64), column(stars_px[:, 0]),
            column(stars_px[:, 1]), self.search_px, MATCH_BIN_PX, 1.5, self._hist)  # fmt: skip
        n = stars_px.shape[0]
        need = min(max(self.min_stars, int(0.4 * n)), n)
        if stars >= need:
            self.candidates.add(t_us, math.hypot(dx, dy))
        min_move_px = max(min_move_px, self.candidates.least_step_px(t_us))
        if stars < need or math.hypot(dx, dy) < min_move_px or events < 1.5 * here:
            if self.silent_us > 2_000_000:  # long lost: forget the past rate
                self.assigned_rate *= 0.5
            return None
        shaking = self.candidates.recent(t_us).size >= CONFIRM_LOOKS
        if field_px is not None and shaking and not self._seen_twice(t_us, field_px + [dx, dy]):
            return None
        self.silent_us, self.burst_until_us = 0, -1
        self._pending = None
        return Jump(np.array([dx, dy]), events)

    def _seen_twice(self, t_us: int, place: np.ndarray) -> bool:
        """Whether ``place`` was found by a look AGREE_US before, within AGREE_PX (a look
        sooner saw the same ON events: the place waits for a later one); a place not seen
        before waits for its second look."""
        seen = self._pending
        if seen is not None and t_us - seen[0] <= AGREE_US[1]:
            if np.hypot(*(place - seen[1])) <= AGREE_PX:
                return t_us - seen[0] >= AGREE_US[0]
        self._pending = (t_us, place)
        return False

    @property
    def watching(self) -> bool:
        """Whether a step may be under way (no new stars then)."""
        return bool(self.silent_us) or self._last_t_us <= self.burst_until_us


class VelocityHistory:
    """The filter's velocity at the end of each of the last ticks (a ring)."""

    def __init__(self, keep: int = 64) -> None:
        self.t_us = np.full(keep, np.iinfo(np.int64).min, np.int64)
        self.v = np.zeros((keep, 2))
        self.n = 0

    def add(self, t_us: int, vx: float, vy: float) -> None:
        i = self.n % self.t_us.size
        self.t_us[i], self.v[i] = t_us, (vx, vy)
        self.n += 1

    def before(self, t_us: int, now: np.ndarray) -> np.ndarray:
        """The newest velocity at or before ``t_us``; the oldest kept if none is that old,
        ``now`` if none is kept."""
        if not self.n:
            return now.copy()
        old = self.t_us <= t_us
        if not old.any():
            old = self.t_us == self.t_us[self.t_us > np.iinfo(np.int64).min].min()
        i = np.flatnonzero(old)[np.argmax(self.t_us[old])]
        return self.v[i].copy()
