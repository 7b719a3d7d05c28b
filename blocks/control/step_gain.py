"""Fault matrix row 6: missed steps and step-size drift, seen from the image.

A stepping stage without an encoder reports the steps it counted, not where it went. The
image shows where it went: between two tracker estimates the image moves by the sky's
own drift minus the true stage motion over the pixel pitch. Per axis, recursive least
squares with forgetting fits  -pitch * d(image) = g * d(reported) + v * dt  (g the step
gain, v the sky's drift in um/s) on the intervals where the stage moved at least
``min_move_um`` (so the fit is excited by real moves, not noise). The gain is published
within ``[min_gain, max_gain]``; a raw estimate outside is reported, not used.
"""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.perception import TranslationEstimate
from ultrafine.blocks.messages.stage import StageState, StepGain
from ultrafine.blocks.messages.stage_history import position_at
from ultrafine.blocks.sensor import SENSOR
from ultrafine.runtime.block import Block, Input, Output, on
from ultrafine.runtime.params import Param, ParamError


class StepGainEstimator(Block):
    """Compares the stage's reported motion with the image's, re-estimates the step gain."""

    estimate = Input(TranslationEstimate, doc="the tracker's image position (px)")
    stage = Input(StageState, doc="the stage's reported (counted) position", keep=512)
    gain = Output(StepGain, doc="the step gain per axis, within bounds")
    pitch_um = Param(SENSOR.pitch_um, doc="pixel pitch: image px to stage um", unit="um", gt=0)
    min_move_um = Param(1.0, doc="intervals with less stage motion are not used", unit="um", gt=0)
    forget = Param(0.97, doc="RLS forgetting factor per used interval", gt=0.5, max=1)
    min_gain = Param(0.5, doc="lowest gain used", gt=0)
    max_gain = Param(1.5, doc="highest gain used", gt=0)
    tolerance = Param(0.05, doc="a gain further than this from 1 is a detected fault", gt=0)
    min_samples = Param(4, doc="intervals per axis before the estimate is published", min=1)

    @classmethod
    def check_params(cls, v: dict) -> None:
        if not v["min_gain"] < 1.0 < v["max_gain"]:
            raise ParamError("the bounds must hold 1: min_gain < 1 < max_gain")

    def start(self) -> None:
        self.theta = np.array([[1.0, 0.0], [1.0, 0.0]])  # per axis: gain, drift (um/s)
        self.P = np.stack([np.eye(2) * 100.0, np.eye(2) * 100.0])
        self.n = np.zeros(2, dtype=int)
        self._last: tuple[int, np.ndarray, np.ndarray] | None = None
        self.detections = 0
        self._reported = False

    @on(estimate)
    def update(self, e: TranslationEstimate) -> None:
        if not e.valid:
            self._last = None  # no interval across a loss of the field
            return
        img = np.array([e.x_px, e.y_px])
        pos = position_at(self.stage.history, e.t_us, np.full(2, np.nan))
        last, self._last = self._last, (e.t_us, img, pos)
        if last is None or np.isnan(pos).any() or np.isnan(last[2]).any():
            return
        dt = (e.t_us - last[0]) / 1e6
        moved, seen = pos - last[2], -self.pitch_um * (img - last[1])
        for axis in (0, 1):
            if abs(moved[axis]) >= self.min_move_um and dt > 0:
                self._rls(axis, np.array([moved[axis], dt]), seen[axis])
        if self.n.min() >= self.min_samples:
            self._publish(e.t_us)

    def _rls(self, axis: int, phi: np.ndarray, y: float) -> None:
        P, th, lam = self.P[axis], self.theta[axis], self.forget
        k = P @ phi / (lam + phi @ P @ phi)
        self.theta[axis] = th + k * (y - phi @ th)
        self.P[axis] = (P - np.outer(k, phi @ P)) / lam
        self.n[axis] += 1

    def _publish(self, t_us: int) -> None:
        raw = self.theta[:, 0]
        g = np.clip(raw, self.min_gain, self.max_gain)
        out = bool(np.any(raw != g))
        detected = bool(np.any(np.abs(raw - 1.0) > self.tolerance))
        if detected and not self._reported:
            self._reported = True
            self.detections += 1
            self.warn(
                f"{self.name}: step gain {raw[0]:.3f} x, {raw[1]:.3f} y (missed steps or "
                f"step-size drift){': out of bounds' if out else ''}"
            )
        elif not detected:
            self._reported = False
        self.metric(f"{self.name}_gain_x", float(g[0]))
        self.metric(f"{self.name}_gain_y", float(g[1]))
        self.gain.publish(
            StepGain(
                t_us=t_us,
                gain_x=float(g[0]),
                gain_y=float(g[1]),
                detected=detected,
                out_of_bounds=out,
                samples=int(self.n.min()),
            )
        )
