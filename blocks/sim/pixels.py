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

from ultrafine.blocks.sim.pixel_kernels import filter_levels, fire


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
        lref = self.l_ref[idx]
        lf, cand = filter_levels(c, a, self.l_filtered[idx], lref, self._c_on_idx, self._c_off_idx)
        self.l_filtered[idx] = lf[-1]
        if cand.size == 0:
            return _no_events()
        return self._events(
            idx[cand], lf[:, cand], lref[cand], log_i[:, cand], tau[:, cand], times_us, dts, cand
        )

    def _events(self, pix, lf, lref, l_in, tau, times_us, dts, cand):
        """Step by step through the window for the candidate pixels ``pix`` (compiled:
        ``pixel_kernels.fire``): fire, move the reference level, keep the refractory clock;
        write the state back."""
        t_last = self.t_last[pix]
        j, pol, t = fire(
            np.ascontiguousarray(lf), np.ascontiguousarray(l_in), np.ascontiguousarray(tau),
            lref, t_last, self._c_on_idx[cand], self._c_off_idx[cand],
            np.asarray(times_us, dtype=np.float64), dts, float(self.p.refractory_us),
        )  # fmt: skip
        self.l_ref[pix], self.t_last[pix] = lref, t_last
        if j.size == 0:
            return _no_events()
        return pix[j], pol, t


def _no_events():
    return np.zeros(0, np.int64), np.zeros(0, np.uint8), np.zeros(0)
