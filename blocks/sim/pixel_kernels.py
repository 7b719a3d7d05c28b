"""The event pixel's firing, compiled (numba): ``pixels.PixelArray``'s step-by-step logic for
the pixels whose filtered level leaves their threshold band in a window.

For each step of the window, in pixel order, a pixel beyond a threshold fires one event per
level it crossed (at most ``MAX_EVENTS_PER_STEP``), each at the time the filtered level
crosses it (straight between the step's ends, or exactly exponential where the input is
constant over the step), then held off by the refractory period; events pushed past the
step's end are not fired, and the reference level moves by one threshold per event fired.
The arithmetic is numpy's, in the same order and precision (float32 levels, float64 times),
so the events are those of the array code it replaces, in the same order.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

MAX_EVENTS_PER_STEP = 64  # per pixel and step: caps a pathological jump


@njit(cache=True, nogil=True)
def filter_levels(c, a, lf0, lref, c_on, c_off):
    """The filtered log level through the window, ``lf[k + 1] = c[k] + a[k] lf[k]`` (float32,
    as numpy computes it), and the pixels whose level leaves the threshold band in it."""
    n_steps, m = c.shape
    lf = np.empty((n_steps + 1, m), np.float32)
    lf[0] = lf0
    hi, lo = lf0.copy(), lf0.copy()
    for k in range(n_steps):
        for j in range(m):
            v = c[k, j] + a[k, j] * lf[k, j]
            lf[k + 1, j] = v
            hi[j] = max(hi[j], v)
            lo[j] = min(lo[j], v)
    cand = np.empty(m, np.int64)
    n = 0
    for j in range(m):
        if hi[j] - lref[j] >= c_on[j] or lref[j] - lo[j] >= c_off[j]:
            cand[n] = j
            n += 1
    return lf, cand[:n]


@njit(cache=True, nogil=True, inline="always")
def _crossing_us(level, k, j, lf, l_in, tau, dt):
    """When (us after the step's start) the filtered level crosses ``level`` in step ``k``."""
    lf_a = lf[k, j]
    span = lf[k + 1, j] - lf_a
    if span == 0:
        span = np.float32(1.0)
    frac = (level - lf_a) / span
    if l_in[k + 1, j] == l_in[k, j]:  # a constant input: the response is exponential
        gap = lf[k, j] - l_in[k + 1, j]
        if gap == 0:
            gap = np.float32(1.0)
        ratio = (level - l_in[k + 1, j]) / gap
        if 0 < ratio < 1:
            frac = -tau[k, j] * math.log(ratio) / dt
    return min(max(frac, 0.0), 1.0) * dt


@njit(cache=True, nogil=True)
def fire(lf, l_in, tau, lref, t_last, c_on, c_off, times_us, dts, refractory_us):
    """Step the candidate pixels through the window; ``lref`` (float32) and ``t_last``
    (float64) are updated in place. Returns (candidate index, polarity, time us) of the
    events, step by step, pixels in order, each pixel's events in time order."""
    n_steps, m = dts.shape[0], lref.shape[0]
    cap = 1024
    out_j = np.empty(cap, np.int64)
    out_p = np.empty(cap, np.uint8)
    out_t = np.empty(cap, np.float64)
    n_out = 0
    r = refractory_us
    for k in range(n_steps):
        t_a, dt = times_us[k], dts[k]
        for j in range(m):
            d = lf[k + 1, j] - lref[j]
            if d >= c_on[j]:
                sign, thr, pol = 1.0, c_on[j], np.uint8(1)
            elif d <= -c_off[j]:
                sign, thr, pol = -1.0, c_off[j], np.uint8(0)
            else:
                continue
            n = min(int(abs(d) / thr), MAX_EVENTS_PER_STEP)
            base = t_last[j] - t_a + r  # the refractory period after the last event
            v = -np.inf  # running maximum of t_i - (i - 1) r
            n_acc = 0
            last = 0.0
            for i in range(1, n + 1):
                level = lref[j] + (sign * thr) * i
                t = _crossing_us(level, k, j, lf, l_in, tau, dt)
                v = max(v, t - (i - 1) * r)
                t_ev = max(v, base) + (i - 1) * r
                if not t_ev < dt:
                    break  # later crossings are later still: they wait for the next step
                if n_out == cap:
                    cap *= 2
                    out_j, out_p, out_t = _grown(out_j, out_p, out_t, cap)
                out_j[n_out], out_p[n_out], out_t[n_out] = j, pol, t_ev + t_a
                n_out += 1
                n_acc += 1
                last = t_ev + t_a
            lref[j] = np.float32(lref[j] + sign * n_acc * thr)
            if n_acc > 0:
                t_last[j] = last
    return out_j[:n_out], out_p[:n_out], out_t[:n_out]


@njit(cache=True, nogil=True)
def _grown(out_j, out_p, out_t, cap):
    n = out_j.shape[0]
    j, p, t = np.empty(cap, np.int64), np.empty(cap, np.uint8), np.empty(cap, np.float64)
    j[:n], p[:n], t[:n] = out_j, out_p, out_t
    return j, p, t
