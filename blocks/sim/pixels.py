"""The event pixel: log-intensity change detection with mismatch, refractory period and a
photoreceptor whose bandwidth falls with light.

Each pixel low-pass filters its log photocurrent with a time constant that grows as the
light falls (tau = tau_bright * i_bright / I, within [tau_bright, tau_max]), so faint stars
give fewer and later events. An ON event fires each time the filtered value rises a
contrast threshold above the pixel's reference level, an OFF event each time it falls one
below; the reference moves by one threshold per event. Thresholds differ from pixel to
pixel (Gaussian mismatch). After an event the pixel is blind for the refractory period;
crossings it misses then fire afterwards, when the level is still beyond the threshold.

State is kept for the whole sensor, but only the pixels handed to :meth:`advance` (those
near stars) are computed: elsewhere the light is the flat background, which makes no
events (the noise model adds background activity separately).
"""

from __future__ import annotations

import dataclasses

import numpy as np

MAX_EVENTS_PER_STEP = 64  # per pixel and step: caps a pathological jump


@dataclasses.dataclass(frozen=True)
class PixelParams:
    contrast_on: float = 0.2
    contrast_off: float = 0.2
    contrast_sigma: float = 0.03
    refractory_us: float = 100.0
    tau_bright_us: float = 200.0
    i_bright_e_per_s: float = 1e6
    tau_max_us: float = 50_000.0


class PixelArray:
    """Per-pixel state of a width x height event sensor."""

    def __init__(self, width: int, height: int, params: PixelParams, rng: np.random.Generator):
        n = width * height
        self.width, self.height, self.p = width, height, params
        floor = 0.25 * min(params.contrast_on, params.contrast_off)
        # float32: log intensities need 1e-6, not 1e-15, and half the memory traffic is time
        self.c_on = np.maximum(
            rng.normal(params.contrast_on, params.contrast_sigma, n), floor
        ).astype(np.float32)
        self.c_off = np.maximum(
            rng.normal(params.contrast_off, params.contrast_sigma, n), floor
        ).astype(np.float32)
        self.l_filtered = np.zeros(n, dtype=np.float32)
        self.l_ref = np.zeros(n, dtype=np.float32)
        self.t_last = np.full(n, -1e18)
        self.initialised = np.zeros(n, dtype=bool)
        self._last_idx: np.ndarray | None = None

    def advance(self, idx: np.ndarray, times_us: np.ndarray, intensity: np.ndarray):
        """Step the pixels ``idx`` (flat indices, no repeats) through ``times_us`` (n + 1
        increasing times) under ``intensity`` (n + 1, len(idx)) in e-/s, linear in log
        between the times.

        Returns the events as arrays (flat index, polarity 1/0, time in us as float).
        """
        p = self.p
        intensity = intensity.astype(np.float32)
        log_i = np.log(intensity)
        if idx is not self._last_idx:  # a new box layout: gather its per-pixel constants
            self._last_idx = idx
            self._c_on_idx, self._c_off_idx = self.c_on[idx], self.c_off[idx]
            fresh = ~self.initialised[idx]
            if fresh.any():
                f = idx[fresh]
                self.l_filtered[f] = self.l_ref[f] = log_i[0, fresh]
                self.initialised[f] = True
        n_steps = len(times_us) - 1
        t64 = np.asarray(times_us, dtype=np.float64)
        dts = t64[1:] - t64[:-1]  # np.diff, without its per-call overhead
        dt32 = dts.astype(np.float32)[:, None]
        # The filter is linear: lf_k = c_k + a_k lf_(k-1), exact for an input ramping
        # linearly in each step. Only the few pixels whose filtered level leaves the
        # threshold band during the window need the step-by-step event logic.
        # (maximum/minimum rather than np.clip: the same values, less call overhead)
        tau = np.minimum(
            np.maximum(
                np.float32(p.tau_bright_us * p.i_bright_e_per_s) / intensity[1:],
                np.float32(p.tau_bright_us),
            ),
            np.float32(p.tau_max_us),
        )
        a = np.exp(-dt32 / tau)
        ramp = (log_i[1:] - log_i[:-1]) * (tau / dt32)
        c = log_i[1:] - ramp - a * (log_i[:-1] - ramp)
        lf = np.empty_like(log_i)
        lf[0] = self.l_filtered[idx]
        for k in range(n_steps):
            lf[k + 1] = c[k] + a[k] * lf[k]
        self.l_filtered[idx] = lf[-1]
        lref = self.l_ref[idx]
        # (np.nonzero(...)[0] is np.flatnonzero on 1-D arrays, with less call overhead)
        cand = np.nonzero(
            (lf.max(axis=0) - lref >= self._c_on_idx) | (lref - lf.min(axis=0) >= self._c_off_idx)
        )[0]
        if cand.size == 0:
            return _no_events()
        return self._events(
            idx[cand], lf[:, cand], lref[cand], log_i[:, cand], tau[:, cand], times_us, dts, cand
        )

    def _events(self, pix, lf, lref, l_in, tau, times_us, dts, cand):
        """Step by step through the window for the candidate pixels ``pix``: fire, move the
        reference level, keep the refractory clock; write the state back."""
        t_last = self.t_last[pix]
        c_on, c_off = self._c_on_idx[cand], self._c_off_idx[cand]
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
            n_acc, last_t, t_ev, grp = self._fire(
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
        self.l_ref[pix], self.t_last[pix] = lref, t_last
        if not out_idx:
            return _no_events()
        return np.concatenate(out_idx), np.concatenate(out_pol), np.concatenate(out_t)

    def _fire(self, sign, d, c, shape, lref, t_last, t_a):
        """Events of pixels that crossed in one step: the crossing time of each level, then
        the refractory period. ``sign`` is +1 (ON) or -1 (OFF)."""
        r, dt = self.p.refractory_us, shape.dt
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


def _no_events():
    return np.zeros(0, np.int64), np.zeros(0, np.uint8), np.zeros(0)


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
