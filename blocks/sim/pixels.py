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
        log_i = np.log(intensity, dtype=np.float32)
        intensity = intensity.astype(np.float32)
        if idx is not self._last_idx:  # a new box layout: gather its per-pixel constants
            self._last_idx = idx
            self._c_on_idx, self._c_off_idx = self.c_on[idx], self.c_off[idx]
            fresh = ~self.initialised[idx]
            if fresh.any():
                f = idx[fresh]
                self.l_filtered[f] = self.l_ref[f] = log_i[0, fresh]
                self.initialised[f] = True
        n_steps = len(times_us) - 1
        dts = np.diff(np.asarray(times_us, dtype=np.float64))
        dt32 = dts.astype(np.float32)[:, None]
        # The filter is linear: lf_k = c_k + a_k lf_(k-1), exact for an input ramping
        # linearly in each step. Only the few pixels whose filtered level leaves the
        # threshold band during the window need the step-by-step event logic.
        tau = np.clip(
            np.float32(p.tau_bright_us * p.i_bright_e_per_s) / intensity[1:],
            np.float32(p.tau_bright_us),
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
        cand = np.flatnonzero(
            (lf.max(axis=0) - lref >= self._c_on_idx) | (lref - lf.min(axis=0) >= self._c_off_idx)
        )
        if cand.size == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.uint8), np.zeros(0)
        pix = idx[cand]
        lf, lref = lf[:, cand], lref[cand]
        l_in, tau_c = log_i[:, cand], tau[:, cand]
        t_last, c_on, c_off = self.t_last[pix], self.c_on[pix], self.c_off[pix]
        out_idx, out_pol, out_t = [], [], []
        for k in range(n_steps):
            d = lf[k + 1] - lref
            up = d >= c_on
            sel = np.flatnonzero(up | (-d >= c_off))
            if sel.size == 0:
                continue
            up = up[sel]
            sign = np.where(up, 1.0, -1.0)
            thr = np.where(up, c_on[sel], c_off[sel])
            shape = _StepShape(
                lf[k, sel],
                lf[k + 1, sel],
                l_in[k, sel],
                l_in[k + 1, sel],
                tau_c[k, sel],
                float(dts[k]),
            )
            n_acc, last_t, t_ev, grp = self._fire(
                sign, d[sel], thr, shape, lref[sel], t_last[sel], float(times_us[k])
            )
            lref[sel] += sign * n_acc * thr
            t_last[sel] = np.where(n_acc > 0, last_t, t_last[sel])
            out_idx.append(pix[sel[grp]])
            out_pol.append(up[grp].astype(np.uint8))
            out_t.append(t_ev)
        self.l_ref[pix], self.t_last[pix] = lref, t_last
        if not out_idx:
            return np.zeros(0, np.int64), np.zeros(0, np.uint8), np.zeros(0)
        return np.concatenate(out_idx), np.concatenate(out_pol), np.concatenate(out_t)

    def _fire(self, sign, d, c, shape, lref, t_last, t_a):
        """Events of pixels that crossed in one step: the crossing time of each level, then
        the refractory period. ``sign`` is +1 (ON) or -1 (OFF)."""
        r, dt = self.p.refractory_us, shape.dt
        n = np.minimum((np.abs(d) / c).astype(np.int64), MAX_EVENTS_PER_STEP)
        if n.max() == 1:  # the common case: one crossing per pixel, no grouping needed
            t_ev = np.maximum(shape.crossing_us(lref + sign * c), t_last - t_a + r)
            accepted = t_ev < dt
            grp = np.flatnonzero(accepted)
            return accepted.astype(np.int64), t_ev + t_a, t_ev[grp] + t_a, grp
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


class _StepShape:
    """The filtered level over one step, for finding when it crosses a level.

    Where the input is constant over the step (after a jump: a stage move, a screen
    refresh) the response is exactly exponential and the crossing time is solved for;
    elsewhere the filtered level is taken as straight between the step's ends.
    """

    def __init__(self, lf_a, lf_b, l_a, l_b, tau, dt: float) -> None:
        self.lf_a, self.lf_b, self.l_a, self.l_b, self.tau, self.dt = lf_a, lf_b, l_a, l_b, tau, dt

    def take(self, i) -> _StepShape:
        return _StepShape(
            self.lf_a[i], self.lf_b[i], self.l_a[i], self.l_b[i], self.tau[i], self.dt
        )

    def crossing_us(self, level) -> np.ndarray:
        span = self.lf_b - self.lf_a
        frac = (level - self.lf_a) / np.where(span == 0, 1.0, span)
        gap = self.lf_a - self.l_b
        ratio = (level - self.l_b) / np.where(gap == 0, 1.0, gap)
        exact = (self.l_a == self.l_b) & (ratio > 0) & (ratio < 1)
        if exact.any():
            with np.errstate(divide="ignore"):
                t_exp = -self.tau * np.log(np.where(exact, ratio, 1.0)) / self.dt
            frac = np.where(exact, t_exp, frac)
        return np.clip(frac, 0.0, 1.0) * self.dt
