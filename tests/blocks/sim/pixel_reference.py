"""The event pixel's firing as array code: what ``blocks/sim/pixel_kernels.py`` compiled.

Kept only as the reference that ``tests/blocks/sim/test_pixel_kernels.py`` checks the
compiled kernel against, event by event (copied from ``pixels.py`` before the kernel).
"""

from __future__ import annotations

import numpy as np

MAX_EVENTS_PER_STEP = 64


def _no_events():
    return np.zeros(0, np.int64), np.zeros(0, np.uint8), np.zeros(0)


def reference_events(px, pix, lf, lref, l_in, tau, times_us, dts, cand):
    """The array code that ``pixel_kernels.fire`` replaced (``px``: a PixelArray), kept as the
    reference its compiled twin is checked against."""
    t_last = px.t_last[pix]
    c_on, c_off = px._c_on_idx[cand], px._c_off_idx[cand]
    neg_c_off = -c_off  # d <= -c_off is exactly -d >= c_off, one pass fewer per step
    window = _WindowShape(lf, l_in, tau)
    out_idx, out_pol, out_t = [], [], []
    for k in range(len(dts)):
        d = lf[k + 1] - lref
        up = d >= c_on
        sel = np.nonzero(up | (d <= neg_c_off))[0]
        if sel.size == 0:
            continue
        up = up[sel]
        sign = np.where(up, 1.0, -1.0)
        thr = np.where(up, c_on[sel], c_off[sel])
        lref_sel, t_last_sel = lref[sel], t_last[sel]
        n_acc, last_t, t_ev, grp = _fire(px,
            sign,
            d[sel],
            thr,
            window.step(k, sel, float(dts[k])),
            lref_sel,
            t_last_sel,
            float(times_us[k]),
        )
        lref[sel] = lref_sel + sign * n_acc * thr
        t_last[sel] = np.where(n_acc > 0, last_t, t_last_sel)
        out_idx.append(pix[sel[grp]])
        out_pol.append(up[grp].astype(np.uint8))
        out_t.append(t_ev)
    px.l_ref[pix], px.t_last[pix] = lref, t_last
    if not out_idx:
        return _no_events()
    return np.concatenate(out_idx), np.concatenate(out_pol), np.concatenate(out_t)

def _fire(px, sign, d, c, shape, lref, t_last, t_a):
    """Events of pixels that crossed in one step: the crossing time of each level, then
    the refractory period. ``sign`` is +1 (ON) or -1 (OFF)."""
    r, dt = px.p.refractory_us, shape.dt
    q = np.abs(d) / c  # at least 1: every pixel here crossed once
    if q.max() < 2.0:  # the common case: one crossing per pixel, no grouping needed
        t_ev = np.maximum(shape.crossing_us(lref + sign * c), t_last - t_a + r)
        accepted = t_ev < dt
        grp = np.nonzero(accepted)[0]
        return accepted.astype(np.int64), t_ev + t_a, t_ev[grp] + t_a, grp
    n = np.minimum(q.astype(np.int64), MAX_EVENTS_PER_STEP)
    grp = np.repeat(np.arange(n.size), n)
    starts = np.cumsum(n) - n
    k = np.arange(grp.size) - starts[grp] + 1  # 1 .. n within each pixel
    t = shape.take(grp).crossing_us(lref[grp] + (sign * c)[grp] * k)  # relative to t_a
    # t'_k = max(t_k, t'_(k-1) + r, t_last + k r): a grouped running maximum of
    # t_j - (j - 1) r, kept apart per pixel by an offset larger than any value.
    big = 4.0 * (dt + (MAX_EVENTS_PER_STEP + 1) * r)
    offset = grp * big
    v = np.maximum.accumulate(t - (k - 1) * r + offset) - offset
    t_ev = np.maximum(v, (t_last - t_a + r)[grp]) + (k - 1) * r
    accepted = t_ev < dt
    n_acc = np.bincount(grp[accepted], minlength=n.size)
    # accepted events are a prefix of each pixel's run: the last is at start + n_acc - 1
    last_t = np.where(n_acc > 0, t_ev[np.maximum(starts + n_acc - 1, 0)] + t_a, -1e18)
    return n_acc, last_t, t_ev[accepted] + t_a, grp[accepted]


class _WindowShape:
    """What the crossing times need of every step of a window, computed once for all the
    candidate pixels (whole-array passes) instead of once per step."""

    def __init__(self, lf, l_in, tau) -> None:
        self.lf, self.l_in, self.tau = lf, l_in, tau
        span = lf[1:] - lf[:-1]
        self.span = np.where(span == 0, 1.0, span)
        self.flat_in = l_in[1:] == l_in[:-1]  # the input is constant over the step
        self.any_flat = self.flat_in.any(axis=1)
        if self.any_flat.any():
            gap = lf[:-1] - l_in[1:]
            self.gap = np.where(gap == 0, 1.0, gap)

    def step(self, k: int, sel: np.ndarray, dt: float) -> _StepShape:
        """The shape of step ``k`` for the pixels ``sel``."""
        if not self.any_flat[k]:  # no exponential segment: only the straight-line part
            return _StepShape(self.lf[k, sel], self.span[k, sel], None, None, None, None, dt)
        return _StepShape(
            self.lf[k, sel],
            self.span[k, sel],
            self.flat_in[k, sel],
            self.l_in[k + 1, sel],
            self.gap[k, sel],
            self.tau[k, sel],
            dt,
        )


class _StepShape:
    """The filtered level over one step, for finding when it crosses a level.

    Where the input is constant over the step (after a jump: a stage move, a screen
    refresh) the response is exactly exponential and the crossing time is solved for;
    elsewhere the filtered level is taken as straight between the step's ends. ``span``
    and ``gap`` have their zeros replaced by 1 (they are only divided by); ``flat`` is
    None when no pixel of the step has a constant input.
    """

    def __init__(self, lf_a, span, flat, l_b, gap, tau, dt: float) -> None:
        self.lf_a, self.span, self.flat, self.l_b, self.gap, self.tau = (
            lf_a,
            span,
            flat,
            l_b,
            gap,
            tau,
        )
        self.dt = dt

    def take(self, i) -> _StepShape:
        if self.flat is None:
            return _StepShape(self.lf_a[i], self.span[i], None, None, None, None, self.dt)
        return _StepShape(
            self.lf_a[i], self.span[i], self.flat[i], self.l_b[i], self.gap[i], self.tau[i], self.dt
        )

    def crossing_us(self, level) -> np.ndarray:
        frac = (level - self.lf_a) / self.span
        if self.flat is not None:
            ratio = (level - self.l_b) / self.gap
            exact = self.flat & (ratio > 0) & (ratio < 1)
            if exact.any():
                with np.errstate(divide="ignore"):
                    t_exp = -self.tau * np.log(np.where(exact, ratio, 1.0)) / self.dt
                frac = np.where(exact, t_exp, frac)
        return np.minimum(np.maximum(frac, 0.0), 1.0) * self.dt  # np.clip, less overhead
