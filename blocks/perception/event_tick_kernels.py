"""The event tracker's once-a-tick work that runs every tick, compiled into one call each side
of the Python that runs only sometimes (a step's vote, births, probation, the origin):

* :func:`run_tick`: the counters cleared, the new events (``event_kernels.process_events``),
  the process noise adapted, the filter predicted to the tick's end, the free events older
  than the grid's memory expired;
* :func:`count_seen`: the confirmed stars seen this tick, and lately;
* :func:`drop_stars`: silent stars and stars off the sensor out of the map.

One call instead of a dozen numpy ones: at 10 ms windows their overhead was half the tick.
"""

from __future__ import annotations

from numba import njit

from ultrafine.blocks.perception import event_kernels as k
from ultrafine.blocks.perception import event_map_kernels as mk
from ultrafine.blocks.perception.event_kernels import expire_free, predict, process_events

CONFIRMED = k.CONFIRMED
SETTLE_TICKS = 3  # ticks a step settles before the hypotheses are compared
# the field is taken to move on only where holding it leaves the events off by more than
# half a pixel a tick: the freer hypothesis always fits the events it learns from better,
# and a hold's jitter (0.2 px a tick at 1e-8) is no motion
HELD_OFF_PX2 = 0.25


@njit(cache=True, nogil=True)
def run_tick(
    xs, ys, ps, ts, t_end_us, expire_before_us, width, height, update, shx, shy,
    hot, epoch_us, hot_min, hot_ratio, kf, ctr,
    star_cell, star_m, star_state, star_sum, star_n, star_last, star_tick, star_t0,
    grid, grid_mask_x, grid_mask_y, grid_w,
    ring_cell, ring_dx, ring_dy, ring_x, ring_y, ring_p, ring_t,
    cand, cand_mark, spawn_min, on_x, on_y, on_t, q_top, bias_events,
):  # fmt: skip
    """A tick's events, then the filter's upkeep (see the module's docstring). Returns the
    map's confirmed stars and stars on probation."""
    for i in range(ctr[k.N_CAND]):  # last tick's candidate cells may be candidates again
        cand_mark[(cand[i, 0] & grid_mask_x) + (cand[i, 1] & grid_mask_y) * grid_w] = False
    ctr[k.N_ASSIGNED] = ctr[k.N_FREE] = ctr[k.N_CAND] = ctr[k.N_UPDATES] = 0
    confirmed = probation = 0
    for j in range(star_state.shape[0]):  # what each tick counts afresh
        star_tick[j] = 0
        if star_state[j] == CONFIRMED:
            star_sum[j, 0] = star_sum[j, 1] = 0.0
            star_n[j] = 0
            confirmed += 1
        elif star_state[j] == k.PROBATION:
            probation += 1
    if xs.shape[0]:
        process_events(xs, ys, ps, ts, width, height, update, shx, shy, hot, epoch_us,
                       hot_min, hot_ratio, kf, ctr, star_cell, star_m, star_state, star_sum,
                       star_n, star_last, star_tick, star_t0, grid, grid_mask_x, grid_mask_y,
                       grid_w, ring_cell, ring_dx, ring_dy, ring_x, ring_y, ring_p, ring_t,
                       cand, cand_mark, spawn_min, on_x, on_y, on_t)  # fmt: skip
    adapt_q(kf, ctr, star_state, star_sum, q_top, bias_events)
    predict(kf, t_end_us)
    if kf[k.A_ALIVE] > 0:
        if kf[k.T_KF] >= kf[k.S_UNTIL]:
            kf[k.A_ALIVE] = 0.0  # settled: the field held
        else:
            predict(kf[k.ALT : k.ALT + k.N_KF], t_end_us)
    expire_free(expire_before_us, ctr, grid, ring_cell, ring_dx, ring_dy, ring_t)
    return confirmed, probation


@njit(cache=True, nogil=True)
def adapt_q(kf, ctr, star_state, star_sum, q_top, bias_events):
    """The process noise follows the tick's mean innovation: events that fall on one side of
    the prediction, all stars together, mean the field moves faster than the model allows (a
    harmonic, a slew starting); unbiased ones let it relax to its floor (a steady hold). One
    star's events come in bursts, so only the sum over all stars and a whole tick is trusted,
    and one biased tick is not enough. Not after a step, while the field settles (its events
    are lopsided then, and the field holds). ``q_top``: the most, as a multiple of the floor."""
    n = ctr[k.N_UPDATES]
    settling = kf[k.T_KF] < kf[k.S_UNTIL]
    if n < 10:
        kf[k.A_SX] = kf[k.A_SY] = kf[k.A_SN] = 0.0  # too few to judge on
        if settling:
            kf[k.QS], ctr[k.N_BIASED] = 1.0, 0
        return
    dx = dy = 0.0
    for j in range(star_state.shape[0]):
        if star_state[j] == CONFIRMED:
            dx += star_sum[j, 0]
            dy += star_sum[j, 1]
    # about chi-square(2) / 2 when unbiased; the events counted at most bias_events, so that
    # a long tick (more events) does not see a lag a short one would not
    z = (dx * dx + dy * dy) / (2 * n * kf[k.R]) * min(bias_events / n, 1.0)
    if settling:
        kf[k.QS], ctr[k.N_BIASED] = 1.0, 0
        _compare(kf, dx / n, dy / n)
        return
    ctr[k.N_BIASED] = ctr[k.N_BIASED] + 1 if z > 4.0 else 0
    if ctr[k.N_BIASED] >= 2:
        kf[k.QS] = min(kf[k.QS] * 4.0, q_top)
    elif z < 2.0:
        kf[k.QS] = max(kf[k.QS] / 2.0, 1.0)


@njit(cache=True, nogil=True)
def _compare(kf, mx, my):
    """While a step settles: which hypothesis the tick's events favour, the field holding
    at its velocity from before the step (the filter) or moving on at the velocity the
    step's tick left (the second filter, ``kf[ALT:]``). Each scores the square of its mean
    innovation per tick (the events of a tick share the platform's jitter: a tick is one
    measurement, not a thousand); after SETTLE_TICKS the second wins if it scores less than
    half, and then the filter takes its state and learns the velocity; the process noise
    stays held until the settling ends (raised on the hold's lopsided ticks, it swung the
    velocity by 30 px/s for 300 ms after steps-s4's step at 5.61 s), unless the field was
    moving before the step too (``A_MOVED``: a sway or slew whose lag the vote took for a
    step; held, a 3 Hz sway of 12 px left the filter behind for good)."""
    if kf[k.A_ALIVE] <= 0:
        return
    na = kf[k.A_SN]
    if kf[k.A_TICKS] < 0:  # the restart's first tick: both still find the position
        kf[k.A_TICKS] += 1
    elif na > 0:
        ax, ay = kf[k.A_SX] / na, kf[k.A_SY] / na
        kf[k.A_SC1] += mx * mx + my * my
        kf[k.A_SC2] += ax * ax + ay * ay
        kf[k.A_TICKS] += 1
    kf[k.A_SX] = kf[k.A_SY] = kf[k.A_SN] = 0.0
    ticks = kf[k.A_TICKS]
    held_off = kf[k.A_SC1] > HELD_OFF_PX2 * ticks  # the events leave the held field behind
    if ticks >= SETTLE_TICKS and held_off and kf[k.A_SC2] < 0.5 * kf[k.A_SC1]:
        alt = kf[k.ALT : k.ALT + k.N_KF]
        for i in range(k.TAU + 1):
            kf[i] = alt[i]
        kf[k.V_UNTIL] = kf[k.T_KF]
        if kf[k.A_MOVED] > 0:
            kf[k.S_UNTIL] = kf[k.T_KF]
        kf[k.A_ALIVE] = 0.0


@njit(cache=True, nogil=True)
def count_seen(star_state, star_tick, star_last, recent_us):
    """(Confirmed stars with events this tick, confirmed stars seen since ``recent_us``)."""
    seen = recent = 0
    for j in range(star_state.shape[0]):
        if star_state[j] == CONFIRMED:
            seen += star_tick[j] > 0
            recent += star_last[j] >= recent_us
    return seen, recent


@njit(cache=True, nogil=True)
def drop_stars(t_us, silent_us, tx, ty, gate, width, height, star_state, star_m, star_last,
               star_anchor, star_cell, star_marked, mask_x, mask_y, grid_w):  # fmt: skip
    """Stars silent since before ``t_us - silent_us`` or off the sensor (beyond ``gate``;
    ``tx``, ``ty``: the map-to-sensor translation) leave the map; returns how many."""
    dropped = 0
    for j in range(star_state.shape[0]):
        if star_state[j] == 0:
            continue
        sx, sy = star_m[j, 0] + tx, star_m[j, 1] + ty
        off = sx < -gate or sx > width - 1 + gate or sy < -gate or sy > height - 1 + gate
        if off or star_last[j] < t_us - silent_us:
            mk.mark_star(star_cell, j, star_marked[j, 0], star_marked[j, 1], gate, mask_x,
                        mask_y, grid_w, False)  # fmt: skip
            star_state[j], star_anchor[j] = 0, False
            dropped += 1
    return dropped
