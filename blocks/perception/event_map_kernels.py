"""The compiled kernels of the event tracker's star map (``event_map.py``): the patches of
free events where stars are born, the grid cells a star's gate covers, and the confirmed
stars' refinement from their innovations. The map's arrays are laid out in
``event_map.py``; the per-event loop that fills them is ``event_kernels.process_events``.
"""

from __future__ import annotations

import math

from numba import njit

from ultrafine.blocks.perception.event_kernels import CELL_PX, patch


@njit(cache=True, nogil=True)
def choose_births(cand, n_cand, grid, mask_x, mask_y, grid_w, star_m, star_state, tx, ty,
                  width, height, margin, sep2, background, out):  # fmt: skip
    """New stars among the candidate cells: a 3 x 3 patch of free events that stands out of
    the background and twice out of the ring of cells around it (a flash or a streak lifts
    the ring too), re-centred on its centroid, on the sensor and ``sep2`` (squared px) from
    every star and every other birth. Writes their map positions to ``out``; returns how many."""
    born = 0
    for i in range(n_cand):
        cx, cy = cand[i, 0], cand[i, 1]
        n3, mx, my = patch(grid, cx, cy, 1, mask_x, mask_y, grid_w)
        n5, _, _ = patch(grid, cx, cy, 2, mask_x, mask_y, grid_w)
        if n3 < 12 or n3 / 9 < 2.0 * (n5 - n3) / 16 + background / 9:
            continue
        n3, mx, my = patch(grid, math.floor(mx / CELL_PX), math.floor(my / CELL_PX), 1, mask_x,
                           mask_y, grid_w)  # fmt: skip
        sx, sy = mx + tx, my + ty
        if not (margin <= sx <= width - 1 - margin and margin <= sy <= height - 1 - margin):
            continue
        near = False
        for j in range(star_m.shape[0]):
            if star_state[j] > 0:
                if (star_m[j, 0] - mx) ** 2 + (star_m[j, 1] - my) ** 2 < sep2:
                    near = True
                    break
        for j in range(born):
            if (out[j, 0] - mx) ** 2 + (out[j, 1] - my) ** 2 < sep2:
                near = True
                break
        if near:
            continue
        out[born, 0], out[born, 1] = mx, my
        born += 1
        if born == out.shape[0]:
            break
    return born


@njit(cache=True, nogil=True)
def mark_star(star_cell, j, mx, my, gate, mask_x, mask_y, grid_w, on):
    """Mark (``on``) or unmark the cells star ``j``'s gate covers around (mx, my)."""
    x0, x1 = math.floor((mx - gate) / CELL_PX), math.floor((mx + gate) / CELL_PX)
    y0, y1 = math.floor((my - gate) / CELL_PX), math.floor((my + gate) / CELL_PX)
    for cy in range(y0, y1 + 1):
        for cx in range(x0, x1 + 1):
            c = (cx & mask_x) + (cy & mask_y) * grid_w
            if on and star_cell[c] < 0:
                star_cell[c] = j
            elif not on and star_cell[c] == j:
                star_cell[c] = -1


@njit(cache=True, nogil=True)
def remark_star(star_cell, j, star_m, star_marked, gate, mask_x, mask_y, grid_w):
    """Star ``j``'s gate cells moved from where they were marked to its position now."""
    mark_star(star_cell, j, star_marked[j, 0], star_marked[j, 1], gate, mask_x, mask_y,
              grid_w, False)  # fmt: skip
    star_marked[j, 0], star_marked[j, 1] = star_m[j, 0], star_m[j, 1]
    mark_star(star_cell, j, star_m[j, 0], star_m[j, 1], gate, mask_x, mask_y, grid_w, True)


@njit(cache=True, nogil=True)
def refine_stars(star_state, star_n, star_sum, star_anchor, star_err, star_err_n, star_m0,
                 star_m, star_marked, prior, star_cell, gate, mask_x, mask_y, grid_w):  # fmt: skip
    """The confirmed stars' map positions from this tick's innovations (see
    ``StarMap.refine``); a star that moved over half a pixel from where its cells were
    marked has them marked again. Returns how many did."""
    n_all = n_ref = 0.0
    dx_all = dy_all = dx_ref = dy_ref = 0.0
    seen = 0
    for j in range(star_state.shape[0]):
        if star_state[j] == 2 and star_n[j] > 0:
            seen += 1
            n_all += star_n[j]
            dx_all += star_sum[j, 0]
            dy_all += star_sum[j, 1]
            if star_anchor[j]:
                n_ref += star_n[j]
                dx_ref += star_sum[j, 0]
                dy_ref += star_sum[j, 1]
    if seen < 2:
        return 0
    if n_ref == 0:
        n_ref, dx_ref, dy_ref = n_all, dx_all, dy_all
    mx, my = dx_ref / n_ref, dy_ref / n_ref
    k = 0
    for j in range(star_state.shape[0]):
        if star_state[j] == 2 and star_n[j] > 0:
            n = star_n[j]
            # offsets from where the star was confirmed: the innovations are from where it is
            star_err[j, 0] += star_sum[j, 0] - n * mx + n * (star_m[j, 0] - star_m0[j, 0])
            star_err[j, 1] += star_sum[j, 1] - n * my + n * (star_m[j, 1] - star_m0[j, 1])
            star_err_n[j] += n
            star_m[j, 0] = star_m0[j, 0] + star_err[j, 0] / (star_err_n[j] + prior)
            star_m[j, 1] = star_m0[j, 1] + star_err[j, 1] / (star_err_n[j] + prior)
            if max(abs(star_m[j, 0] - star_marked[j, 0]),
                   abs(star_m[j, 1] - star_marked[j, 1])) > 0.5:  # fmt: skip
                remark_star(star_cell, j, star_m, star_marked, gate, mask_x, mask_y, grid_w)
                k += 1
    return k


@njit(cache=True, nogil=True)
def fit_probation(star_state, star_n, star_sum, star_t0, t_us, to_fit, star_m, star_marked,
                  star_cell, gate, mask_x, mask_y, grid_w, fits):  # fmt: skip
    """The probation stars with 5 events or more, fitted by least squares over their events
    (position against event time): ``fits[j]`` = position at ``t_us``, velocity (px/s),
    the velocity's weight (events x time spread^2), 1 (0 for the others). Each moves to its fit
    (``to_fit``: before the origin, when the filter stands still) or else to its events'
    mean, and its gate's cells are marked again (``remark_star``), star by star."""
    for j in range(star_state.shape[0]):
        fits[j, 5] = 0.0
        if star_state[j] != 1 or star_n[j] < 5:
            continue
        n = float(star_n[j])
        mx, my, t_bar = star_sum[j, 0] / n, star_sum[j, 1] / n, star_sum[j, 2] / n
        var_t = star_sum[j, 3] / n - t_bar * t_bar
        vx = vy = 0.0
        if var_t > 1e-6:  # events over more than ~1 ms
            vx = (star_sum[j, 4] / n - mx * t_bar) / var_t
            vy = (star_sum[j, 5] / n - my * t_bar) / var_t
        now = (t_us - star_t0[j]) * 1e-6
        px, py = mx + vx * (now - t_bar), my + vy * (now - t_bar)
        fits[j, 0], fits[j, 1], fits[j, 2], fits[j, 3] = px, py, vx, vy
        fits[j, 4], fits[j, 5] = n * max(var_t, 0.0), 1.0
        star_m[j, 0], star_m[j, 1] = (px, py) if to_fit else (mx, my)
        remark_star(star_cell, j, star_m, star_marked, gate, mask_x, mask_y, grid_w)
