"""The compiled per-event loop of the event-driven star tracker (``event_core.py``).

One pass over a tick's new events, each touched once: hot-pixel counting, the translation
predicted at the event's own time, the event assigned to the map star whose gate it falls
in (an asynchronous Kalman update of the translation, or the mean of a star on probation)
or else added to the motion-compensated grid of free events, where stars are born. The
grid and the star lookup live in map coordinates (sensor position minus the translation),
so a star that moves on the sensor stays in one place there: events from a slewing field
accumulate as sharply as from a still one. Both grids wrap (power-of-two sizes), so their
cost never depends on how far the field has moved. Compiled with numba on first use and
cached on disk.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ultrafine.blocks.perception.prefetch import prefetch

CELL_PX = 4  # the grids' cell: a star's core fits in 3 x 3 cells
PROBATION, CONFIRMED = 1, 2  # a map star's states (0: a free slot)
# slots of the float state vector ``kf``: the filter's state (TX .. T_KF), its settings
# (Q .. TAU) and, after a step, where the field was and until when its events are ignored
TX, TY, VX, VY, P00, P01, P11, T_KF, Q, R, GATE2, MARGIN, R_RATE, QS, TAU = range(15)
# a step's old place, ignored until G_UNTIL; its process noise held until S_UNTIL, its
# velocity until V_UNTIL (sooner if the moving hypothesis wins)
GX, GY, G_UNTIL, S_UNTIL, V_UNTIL = range(15, 20)
N_KF = 20
# while a step settles, a second filter tries the other hypothesis (the field moves on at
# the velocity the step's tick left, learning it): kf[ALT:ALT + N_KF], the same layout, and
# its innovations' sums this tick, both filters' scores over the settling, ticks, alive
ALT = N_KF
A_SX, A_SY, A_SN, A_SC1, A_SC2, A_TICKS, A_ALIVE = range(2 * N_KF, 2 * N_KF + 7)
A_MOVED = 2 * N_KF + 7  # 1 if the field moved before the step (then a win frees the process noise)
KF_SIZE = 2 * N_KF + 8
# slots of the integer counters ``ctr``
N_ASSIGNED, N_FREE, N_HOT, N_CAND, N_UPDATES, FREE_HEAD, FREE_TAIL, ON_HEAD, N_OUTSIDE = range(9)
N_BIASED = 9  # ticks in a row whose innovations were biased (event_tick_kernels.adapt_q)
# events ahead whose table entries are prefetched: the tables are touched at random pixels
# and fall out of the cache between ticks; far enough ahead to cover a miss, near enough
# that the translation the cells are found with is still the one they will be looked up at
AHEAD = 12
_NB_DX = np.array([-1, 0, 1, -1, 1, -1, 0, 1])
_NB_DY = np.array([-1, -1, -1, 0, 0, 1, 1, 1])


# a pixel's hot-pixel word: events in its current (bits 0-11) and previous (12-23) epochs,
# the epoch (24-30, modulo 128) and the hot flag (31): one memory access per event
_COUNT = 0xFFF
_HOT = 1 << 31


@njit(cache=True, nogil=True, inline="always")
def _recent(word, e):
    """A pixel's events in its current and previous epochs, as of epoch ``e``."""
    stored = (word >> 24) & 127
    if stored == e & 127:
        return (word & _COUNT) + ((word >> 12) & _COUNT)
    if stored == (e - 1) & 127:
        return word & _COUNT
    return 0


@njit(cache=True, nogil=True)
def process_events(
    xs, ys, ps, ts, width, height, update,  # events (time order) and the sensor
    shx, shy,  # the stage's image shift (px) at each event's time (zeros in open loop)
    hot, epoch_us, hot_min, hot_ratio,  # hot pixels (a word each)
    kf, ctr,  # the translation filter and the counters
    star_cell, star_m, star_state, star_sum, star_n, star_last, star_tick, star_t0,  # the map
    grid, grid_mask_x, grid_mask_y, grid_w,  # free events, map coordinates
    ring_cell, ring_dx, ring_dy, ring_x, ring_y, ring_p, ring_t,  # free events, time order
    cand, cand_mark, spawn_min,  # cells where a star may be born (each once a tick)
    on_x, on_y, on_t,  # the newest ON events, all of them (a ring that overwrites)
):  # fmt: skip
    """Process the events (in time order); ``update`` False (a flash) only counts them.
    The filter's translation is the field's own: an event's position less the stage's
    shift, ``(x - shx, y - shy)``, is where the field alone would have put it."""
    ring_mask = ring_t.shape[0] - 1  # a power of two
    alt = kf[ALT : ALT + N_KF]
    e, e_end = np.int64(0), np.int64(-1)  # the epoch of the events, until e_end (no division)
    n = xs.shape[0]
    for i in range(n):
        if i + AHEAD < n:
            a = i + AHEAD
            ax, ay = np.int64(xs[a]), np.int64(ys[a])
            prefetch(hot, ay * width + ax)
            acx = math.floor((ax - shx[a] - kf[TX]) / CELL_PX)
            acy = math.floor((ay - shy[a] - kf[TY]) / CELL_PX)
            acell = (acx & grid_mask_x) + (acy & grid_mask_y) * grid_w
            prefetch(star_cell, acell)
            prefetch(grid, acell)
        x, y, t = np.int64(xs[i]), np.int64(ys[i]), np.int64(ts[i])
        if x >= width or y >= height:  # off the sensor the stream declares: counted only
            ctr[N_OUTSIDE] += 1
            continue
        pix = y * width + x
        if t >= e_end or t < e_end - epoch_us:
            e = t // epoch_us
            e_end = (e + 1) * epoch_us
        # hot pixels: counts over two epochs; a pixel is hot when it fires far more often
        # than its busiest neighbour (a star lights several pixels together)
        word = np.int64(hot[pix])
        stored = (word >> 24) & 127
        if stored == e & 127:
            cur, prev = word & _COUNT, (word >> 12) & _COUNT
        elif stored == (e - 1) & 127:
            cur, prev = 0, word & _COUNT
        else:
            cur, prev = 0, 0
        cur = min(cur + 1, _COUNT)
        busiest = np.int64(0)
        c = cur + prev
        flag = word & _HOT
        if flag:
            if c < hot_min // 2:
                flag = np.int64(0)
        elif c >= hot_min and (c & 3) == 0:
            for k in range(8):
                nx, ny = x + _NB_DX[k], y + _NB_DY[k]
                if 0 <= nx < width and 0 <= ny < height:
                    busiest = max(busiest, _recent(np.int64(hot[ny * width + nx]), e))
                    if busiest * hot_ratio >= c:
                        break
            if c > hot_ratio * busiest:
                flag = _HOT
        hot[pix] = flag | ((e & 127) << 24) | (prev << 12) | cur
        if flag:
            ctr[N_HOT] += 1
            continue
        if not update:
            continue
        fx, fy = x - shx[i], y - shy[i]  # where the field alone put it
        if ps[i] > 0:  # where the stars are now: what a step is matched on
            j = ctr[ON_HEAD] & (on_t.shape[0] - 1)
            on_x[j], on_y[j], on_t[j] = round(fx), round(fy), t
            ctr[ON_HEAD] += 1
        # the translation at this event's time (constant velocity; the 2 x 2 covariance is
        # the same for both axes: same model, same measurement noise)
        predict(kf, t)
        qx, qy = fx - kf[TX], fy - kf[TY]  # map coordinates
        cx, cy = math.floor(qx / CELL_PX), math.floor(qy / CELL_PX)
        cell = (cx & grid_mask_x) + (cy & grid_mask_y) * grid_w
        s = star_cell[cell]
        if s >= 0:
            dx, dy = qx - star_m[s, 0], qy - star_m[s, 1]
            if dx * dx + dy * dy <= kf[GATE2]:
                star_last[s] = t
                star_tick[s] += 1
                if star_state[s] == 2:
                    if t < kf[G_UNTIL]:
                        # after a step the pixels a star left fire for a while yet: an
                        # event nearer where it was than where it is now is not used, nor
                        # one as far beyond (cutting one tail of the star's events would
                        # pull the estimate past the step)
                        ex = fx - star_m[s, 0] - kf[GX]
                        ey = fy - star_m[s, 1] - kf[GY]
                        d2 = dx * dx + dy * dy
                        mx, my = 2 * dx - ex, 2 * dy - ey
                        if ex * ex + ey * ey < d2 or mx * mx + my * my < d2:
                            continue
                    ctr[N_ASSIGNED] += 1
                    sx, sy = star_m[s, 0] + kf[TX] + shx[i], star_m[s, 1] + kf[TY] + shy[i]
                    m = kf[MARGIN]
                    if m <= sx <= width - 1 - m and m <= sy <= height - 1 - m:
                        star_sum[s, 0] += dx  # the star's innovations: its map error
                        star_sum[s, 1] += dy
                        star_n[s] += 1
                        _update(kf, dx, dy)
                        ctr[N_UPDATES] += 1
                        if kf[A_ALIVE] > 0:
                            predict(alt, t)
                            ax = fx - alt[TX] - star_m[s, 0]
                            ay = fy - alt[TY] - star_m[s, 1]
                            _update(alt, ax, ay)
                            kf[A_SX] += ax
                            kf[A_SY] += ay
                            kf[A_SN] += 1
                else:  # on probation: sums for its position and velocity (least squares)
                    st = (t - star_t0[s]) * 1e-6
                    star_sum[s, 0] += qx
                    star_sum[s, 1] += qy
                    star_sum[s, 2] += st
                    star_sum[s, 3] += st * st
                    star_sum[s, 4] += qx * st
                    star_sum[s, 5] += qy * st
                    star_n[s] += 1
                continue
        # a free event: into the grid and the ring (the ring lets it leave again)
        ctr[N_FREE] += 1
        ox, oy = qx - cx * CELL_PX, qy - cy * CELL_PX
        grid[cell, 0] += 1.0
        grid[cell, 1] += ox
        grid[cell, 2] += oy
        head = ctr[FREE_HEAD]
        j = head & ring_mask
        ring_cell[j], ring_dx[j], ring_dy[j] = cell, ox, oy
        ring_x[j], ring_y[j], ring_p[j], ring_t[j] = round(fx), round(fy), ps[i], t
        ctr[FREE_HEAD] = head + 1
        room = ctr[N_CAND] < cand.shape[0]
        if grid[cell, 0] * 9 >= spawn_min and room and not cand_mark[cell]:
            if patch(grid, cx, cy, 1, grid_mask_x, grid_mask_y, grid_w)[0] >= spawn_min:
                k = ctr[N_CAND]
                cand[k, 0], cand[k, 1] = cx, cy
                cand_mark[cell] = True
                ctr[N_CAND] = k + 1


@njit(cache=True, nogil=True)
def predict(kf, t):
    """The translation at time ``t`` (us): velocity decaying with time constant TAU (s), so
    that a velocity the events no longer confirm (a hold, a pause of the events) cannot
    carry the estimate away; the 2 x 2 covariance is shared by both axes (same model, same
    measurement noise)."""
    dt = (t - kf[T_KF]) * 1e-6
    if dt <= 0:
        return
    a = 1.0 / (1.0 + dt / kf[TAU])  # exp(-dt / tau), to first order and always stable
    b = dt * (1.0 + a) / 2
    kf[TX] += kf[VX] * b
    kf[TY] += kf[VY] * b
    kf[VX] *= a
    kf[VY] *= a
    p00, p01, p11, q = kf[P00], kf[P01], kf[P11], kf[Q] * kf[QS]
    kf[P00] = p00 + 2 * b * p01 + b * b * p11 + q * dt * dt * dt / 3
    kf[P01] = a * (p01 + b * p11) + q * dt * dt / 2
    kf[P11] = a * a * p11 + q * dt
    kf[T_KF] = t


@njit(cache=True, nogil=True, inline="always")
def _update(kf, dx, dy):
    """One event's Kalman update: innovation (dx, dy), both axes with the shared covariance;
    the measurement noise follows the innovations (an event is where the star's light fell,
    within its spread)."""
    s = kf[P00] + kf[R]
    k0, k1 = kf[P00] / s, kf[P01] / s
    if kf[T_KF] < kf[V_UNTIL]:
        # after a step the stars' new pixels fire for hundreds of ms, lopsided: they say
        # where the field is, not how fast it moves, and the velocity kept from before the
        # step holds
        k1 = 0.0
    kf[TX] += k0 * dx
    kf[TY] += k0 * dy
    kf[VX] += k1 * dx
    kf[VY] += k1 * dy
    p00, p01 = kf[P00], kf[P01]
    kf[P00] = p00 - k0 * p00
    kf[P01] = p01 - k0 * p01
    kf[P11] = kf[P11] - k1 * p01
    a = kf[R_RATE]  # the measurement noise: a star's spread
    kf[R] = (1 - a) * kf[R] + a * max(0.5 * (dx * dx + dy * dy) - p00, 0.05)


@njit(cache=True, nogil=True)
def expire_free(before_us, ctr, grid, ring_cell, ring_dx, ring_dy, ring_t):
    """Free events older than ``before_us`` leave the grid (the ring is in time order)."""
    ring_mask = ring_t.shape[0] - 1  # a power of two
    tail, head = ctr[FREE_TAIL], ctr[FREE_HEAD]
    while tail < head:
        j = tail & ring_mask
        if ring_t[j] >= before_us:
            break
        if tail + AHEAD < head:
            prefetch(grid, ring_cell[(tail + AHEAD) & ring_mask])
        c = ring_cell[j]
        grid[c, 0] -= 1.0
        grid[c, 1] -= ring_dx[j]
        grid[c, 2] -= ring_dy[j]
        if grid[c, 0] < 0.5:  # empty: clear the sums' rounding
            grid[c, 0] = grid[c, 1] = grid[c, 2] = 0.0
        tail += 1
    ctr[FREE_TAIL] = tail


@njit(cache=True, nogil=True)
def vote_translation(ex, ey, sx, sy, search_px, bin_px, radius_px, hist):
    """The translation that puts most events on stars: every (event, star) pair within
    ``search_px`` votes for its offset in ``hist`` (square, ``bin_px`` bins, cleared again
    on return); the peak bin's pairs within ``radius_px`` of its centre give the mean
    offset. Returns (dx, dy, events behind it, stars with at least 2 of them, events
    within ``radius_px`` of the stars where they are: the offset 0)."""
    nb = hist.shape[0]
    inv_bin = 1.0 / bin_px  # exact for the power-of-two bins used: the same bins as dividing
    r2 = radius_px * radius_px
    here = 0
    for i in range(ex.shape[0]):
        for j in range(sx.shape[0]):
            dx, dy = ex[i] - sx[j], ey[i] - sy[j]
            if -search_px <= dx < search_px and -search_px <= dy < search_px:
                bx = min(int((dx + search_px) * inv_bin), nb - 1)
                by = min(int((dy + search_px) * inv_bin), nb - 1)
                hist[by, bx] += 1
                here += dx * dx + dy * dy <= r2
    best, bx0, by0 = 0, 0, 0
    for by in range(nb):
        for bx in range(nb):
            if hist[by, bx] > best:
                best, bx0, by0 = hist[by, bx], bx, by
            hist[by, bx] = 0
    cx = (bx0 + 0.5) * bin_px - search_px
    cy = (by0 + 0.5) * bin_px - search_px
    n, mx, my, stars = 0, 0.0, 0.0, 0
    for j in range(sx.shape[0]):
        mine = 0
        for i in range(ex.shape[0]):
            dx, dy = ex[i] - sx[j] - cx, ey[i] - sy[j] - cy
            if dx * dx + dy * dy <= r2:
                mine += 1
                mx += dx
                my += dy
        n += mine
        stars += mine >= 2
    if n == 0:
        return cx, cy, 0, 0, here
    return cx + mx / n, cy + my / n, n, stars, here


@njit(cache=True, nogil=True)
def newest_events(ring_x, ring_y, ring_p, ring_t, tail, head, since_us, on_only, out_x, out_y,
                  dense=None):  # fmt: skip
    """The newest events of a ring (a power of two long; live between counters ``tail`` and
    ``head``, in time order) since ``since_us``, ON events only if ``on_only``: written to
    the end of ``out_x``, ``out_y`` (as many as they hold) in time order. Returns the index
    of the first one written. ``dense`` (the free ring's: its cells, the grid, its masks and
    width, a count): only the events whose 3 x 3 patch of grid cells holds that many free
    events, where a field that has stepped puts its stars' events, standing out of a
    background noise that fills the whole stretch with isolated events."""
    mask = ring_t.shape[0] - 1
    shift = 0  # the grid's width is a power of two: a row is a shift away
    if dense is not None:
        while (1 << shift) < dense[4]:
            shift += 1
    i = out_x.shape[0]
    j = head - 1
    while j >= tail and i > 0:
        r = j & mask
        if ring_t[r] < since_us:
            break
        keep = not on_only or ring_p[r] > 0
        if keep and dense is not None:
            cells, grid, mask_x, mask_y, grid_w, least = dense
            c = cells[r]
            keep = patch_events(grid, c & mask_x, c >> shift, mask_x, mask_y, grid_w) >= least
        if keep:
            i -= 1
            out_x[i], out_y[i] = ring_x[r], ring_y[r]
        j -= 1
    return i


@njit(cache=True, nogil=True)
def patch_events(grid, cx, cy, grid_mask_x, grid_mask_y, grid_w):
    """Events in the 3 x 3 cells around (cx, cy): ``patch``'s count alone, for the dense
    walk, which tests every ON event since a silence (7,000 on a slew's quiet hold) and took
    a quarter of a ms with the centroid's sums and a division per event."""
    x0, x1, x2 = (cx - 1) & grid_mask_x, cx & grid_mask_x, (cx + 1) & grid_mask_x
    n = 0.0
    for ddy in range(-1, 2):
        row = ((cy + ddy) & grid_mask_y) * grid_w
        n += grid[x0 + row, 0] + grid[x1 + row, 0] + grid[x2 + row, 0]
    return n


@njit(cache=True, nogil=True)
def patch(grid, cx, cy, half, grid_mask_x, grid_mask_y, grid_w):
    """Events and map-coordinate centroid of the (2 half + 1)^2 cells around (cx, cy)."""
    n = sx = sy = 0.0
    for ddy in range(-half, half + 1):
        for ddx in range(-half, half + 1):
            c = ((cx + ddx) & grid_mask_x) + ((cy + ddy) & grid_mask_y) * grid_w
            w = grid[c, 0]
            if w > 0:
                n += w
                sx += grid[c, 1] + w * (cx + ddx) * CELL_PX
                sy += grid[c, 2] + w * (cy + ddy) * CELL_PX
    if n <= 0:
        return 0.0, 0.0, 0.0
    return n, sx / n, sy / n
