"""Learning periodic image motion (reaction-wheel harmonics) from the events themselves."""

from __future__ import annotations

import cmath
import math

import numpy as np

from ultrafine.blocks.messages.events import EventPacket
from ultrafine.blocks.messages.harmonics import HarmonicModel, WheelSpeeds
from ultrafine.blocks.messages.perception import StarList
from ultrafine.runtime.block import Block, Input, Output, on
from ultrafine.runtime.params import Param, ParamError


class HarmonicEstimator(Block):
    """Disturbances at known frequencies (wheel speeds from the ADCS) are far above what a
    loop closed through event windows of tens of ms can follow, but a sinusoid is
    predictable: this block learns each one's amplitude and phase so the controller can
    cancel it by feed-forward (adaptive feed-forward, LMS).

    Wheels change speed during an exposure: wired to the ADCS's reported speeds
    (``speeds``), the harmonics follow them. Each learnt amplitude and phase is carried
    over to the new frequency so that the modelled motion is continuous at the report's
    time (the phase of a harmonic whose frequency changes is the integral of it).

    The sensing: an event fires on the side of a star the image is moving towards (ON
    ahead, OFF behind), so the polarity-signed offset of events from their star's centre
    follows the residual motion with a gain ``sense_gain`` and a lag ``sense_phase_deg``
    (measured on the simulator; both only set the learning rate and direction, an error
    of tens of degrees is harmless). Over each ``block_ms`` the signed offsets of the
    events within ``radius_px`` of a detected star, less each star's mean, are fitted by
    least squares with a cosine and a sine per frequency; the model moves a fraction
    ``gain`` of the residual this shows. What is left of a harmonic after feed-forward is
    the residual the next block measures: the model converges to the disturbance.
    """

    events = Input(EventPacket, doc="the camera's events")
    stars = Input(StarList, doc="where the stars are (the detector's centroids)")
    speeds = Input(
        WheelSpeeds,
        doc="the wheels' harmonics' frequencies now, from the ADCS (optional: without it "
        "they stay at freqs_hz)",
        required=False,
    )
    model = Output(HarmonicModel, doc="the learnt harmonics, one per block")
    freqs_hz = Param([47.0], doc="the harmonics' frequencies (the wheels' speeds)", type=list)
    block_ms = Param(200.0, doc="events per fit", unit="ms", gt=0)
    radius_px = Param(3.0, doc="events this close to a star are its own", unit="px", gt=0)
    gain = Param(
        0.3,
        doc="fraction of each measured residual learnt per block (0: learn nothing)",
        min=0,
        max=1,
    )
    sense_gain = Param(2.0, doc="signed event offset per px of residual motion", gt=0)
    sense_phase_deg = Param(30.0, doc="lag of the signed offsets behind the motion", unit="deg")
    max_px = Param(3.0, doc="largest amplitude believed (px)", unit="px", gt=0)
    min_events = Param(300, doc="fewer events near stars in a block: no update", min=1)
    follow_speeds = Param(True, doc="follow the speeds input (false: stay at freqs_hz)")

    @classmethod
    def check_params(cls, values: dict) -> None:
        freqs = values["freqs_hz"]
        if not freqs or not all(isinstance(f, int | float) and f > 0 for f in freqs):
            raise ParamError(f"freqs_hz must be a list of positive frequencies, got {freqs!r}")

    def start(self) -> None:
        self.w = 2 * np.pi * np.array(self.freqs_hz, dtype=float)
        self.h = np.zeros((2, len(self.w)), dtype=complex)  # learnt image motion (px)
        self.turn = cmath.exp(1j * math.radians(self.sense_phase_deg)) / self.sense_gain
        self.block_end_us: int | None = None
        self.parts: list[np.ndarray] = []
        self.updates = 0
        self.bad_speeds = 0

    @on(speeds)
    def follow(self, m: WheelSpeeds) -> None:
        """New frequencies from the ADCS: h e^{i w t0} = h' e^{i w' t0} keeps the model's
        motion (Re h e^{i w t}) continuous at the report's time t0."""
        if not self.follow_speeds:
            return
        new = 2 * np.pi * np.asarray(m.freqs_hz, dtype=float)
        if new.shape != self.w.shape or not np.all(new > 0):
            self.bad_speeds += 1  # counted, not used: one per harmonic, in freqs_hz's order
            return
        self.h *= np.exp(1j * (self.w - new) * (m.t_us / 1e6))[None, :]
        self.w = new

    @on(events)
    def take(self, p: EventPacket) -> None:
        if self.block_end_us is None:
            self.block_end_us = p.t_start_us + int(self.block_ms * 1000)
        if p.t_start_us >= self.block_end_us:
            self._fit()
            period_us = int(self.block_ms * 1000)
            self.block_end_us += period_us * ((p.t_start_us - self.block_end_us) // period_us + 1)
        st = self.stars.latest
        if st is None or not len(st) or not len(p):
            return
        ev = p.events
        dx = ev["x"][:, None] - np.asarray(st.x_px)[None, :]
        dy = ev["y"][:, None] - np.asarray(st.y_px)[None, :]
        r2 = dx * dx + dy * dy
        star = np.argmin(r2, axis=1)
        rows = np.arange(len(ev))
        near = r2[rows, star] <= self.radius_px**2
        if not near.any():
            return
        sign = 2.0 * ev["p"][near] - 1.0
        self.parts.append(
            np.column_stack(
                [
                    ev["t"][near] / 1e6,
                    star[near],
                    sign * dx[rows, star][near],
                    sign * dy[rows, star][near],
                ]
            )
        )

    def _fit(self) -> None:
        a = np.concatenate(self.parts) if self.parts else np.zeros((0, 4))
        self.parts = []
        if len(a) >= self.min_events:
            star = a[:, 1].astype(np.int64)
            n = np.bincount(star)
            for col in (2, 3):  # each star's own mean: its ON/OFF imbalance, not motion
                a[:, col] -= (np.bincount(star, a[:, col]) / np.maximum(n, 1))[star]
            wt = np.outer(a[:, 0], self.w)
            design = np.hstack([np.cos(wt), np.sin(wt)])
            coef, *_ = np.linalg.lstsq(design, a[:, 2:4], rcond=None)
            k = len(self.w)
            z = (coef[:k] - 1j * coef[k:]).T  # per axis, per frequency: signal phasors
            self.h += self.gain * self.turn * z
            mag = np.abs(self.h)
            self.h *= np.minimum(1.0, self.max_px / np.maximum(mag, 1e-12))
            self.updates += 1
        self.model.publish(
            HarmonicModel(
                t_us=int(self.block_end_us),
                freqs_hz=self.w / (2 * np.pi),
                cos_x_px=self.h[0].real.copy(),
                sin_x_px=-self.h[0].imag.copy(),
                cos_y_px=self.h[1].real.copy(),
                sin_y_px=-self.h[1].imag.copy(),
                updates=self.updates,
            )
        )

    def stop(self) -> None:
        """Metrics: per harmonic and axis, the learnt A sin(2 pi f t + phase) as
        ``{name}_{f}hz_x_px`` (A) and ``{name}_{f}hz_x_deg`` (phase), as a disturbance's
        ``sine`` component is specified."""
        self.metric(f"{self.name}_updates", self.updates)
        if self.bad_speeds:
            self.metric(f"{self.name}_bad_speeds", self.bad_speeds)
        for k, f in enumerate(self.freqs_hz):
            for axis, h in zip("xy", self.h[:, k], strict=True):
                cos_px, sin_px = h.real, -h.imag
                self.metric(f"{self.name}_{f:g}hz_{axis}_px", float(math.hypot(cos_px, sin_px)))
                self.metric(
                    f"{self.name}_{f:g}hz_{axis}_deg", math.degrees(math.atan2(cos_px, sin_px))
                )
