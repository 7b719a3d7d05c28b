"""Scoring translation estimates against the simulator's (or a file's) ground truth."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.events import TimeBase
from ultrafine.blocks.messages.perception import TranslationEstimate
from ultrafine.blocks.messages.pointing import PointingTruth
from ultrafine.runtime.block import Block, Input, on
from ultrafine.runtime.params import Param


class OpenLoopEvaluation(Block):
    """Aligns each estimate with the truth at the estimate's own time and measures the
    error of the translation (both relative to the map origin, NOTES.md convention).

    Metrics: ``rmse_arcsec`` (radial RMS of the error), ``rmse_x_arcsec``, ``rmse_y_arcsec``,
    ``max_error_arcsec``, ``tracked_fraction`` (valid estimates / windows), ``batches``.
    ``scored`` (estimates with truth at their time). Writes ``trajectory.csv``:
    ``t_us,est_x_px,est_y_px,true_x_px,true_y_px``, one row per valid estimate, the truth
    ``nan`` where there is none (a recording without ground truth). With ``time_base``
    wired (a replayed file) ``t_us`` there is the file's own time, as its truth CSV has it.
    """

    estimate = Input(TranslationEstimate, doc="tracker or filter output")
    truth = Input(PointingTruth, doc="true translation samples", keep=512)
    time_base = Input(TimeBase, doc="a replayed file's clock (for trajectory.csv)", required=False)
    ifov_arcsec = Param(4.219, doc="angle of one pixel (NOTES.md default)", unit="arcsec", gt=0)
    skip_s = Param(0.0, doc="ignore windows ending by this graph time (start-up)", unit="s", min=0)
    filename = Param("trajectory.csv", doc="file written in the run folder")
    truth_kind = Param(
        "total",
        doc="score against the true translation with jitter "
        "(total) or without (nominal: the low-frequency motion a smoothing "
        "filter recovers, paper 4.3)",
        choices=("total", "nominal"),
    )

    def start(self) -> None:
        self.rows: list[tuple[int, float, float, float, float]] = []
        self.batches = self.valid = 0
        self._origin: tuple[int, float, float] | None = None

    def _truth(self, kind: str):
        """(times, x, y) of the truth received so far, jitter included (total) or not."""
        msgs = [m for m in self.truth.history if len(m.times_us)]
        if not msgs:
            return None
        kx, ky = ("x_px", "y_px") if kind == "total" else ("nominal_x_px", "nominal_y_px")
        t = np.concatenate([m.times_us for m in msgs])
        return (
            t,
            np.concatenate([getattr(m, kx) for m in msgs]),
            np.concatenate([getattr(m, ky) for m in msgs]),
        )

    def _truth_at(self, t_us: float):
        truth = self._truth(self.truth_kind)
        if truth is None or not truth[0][0] <= t_us <= truth[0][-1]:
            return None
        t, x, y = truth
        return float(np.interp(t_us, t, x)), float(np.interp(t_us, t, y))

    def _origin_of(self, e: TranslationEstimate):
        """Where the field really was when the map was taken: the total truth averaged
        over the origin window (the map is an average over it, jitter and all)."""
        truth = self._truth("total")
        if truth is None:
            return None
        t, x, y = truth
        inside = (t >= e.origin_start_us) & (t < e.origin_end_us)
        if e.origin_end_us <= e.origin_start_us or not inside.any():
            at = self._truth_at(e.origin_t_us)
            return None if at is None else at
        return float(x[inside].mean()), float(y[inside].mean())

    @on(estimate)
    def score(self, e: TranslationEstimate) -> None:
        if (e.t_end_us or e.t_us) <= self.skip_s * 1e6:  # windows that end by skip_s
            return
        self.batches += 1
        if not e.valid:
            return
        self.valid += 1
        if self._origin is None or self._origin[0] != e.origin_t_us:
            at = self._origin_of(e)
            self._origin = None if at is None else (e.origin_t_us, *at)
        now = None if self._origin is None else self._truth_at(e.t_us)
        if now is None:  # no truth here (a recording without one): the estimate alone
            self.rows.append((e.t_us, e.x_px, e.y_px, np.nan, np.nan))
            return
        self.rows.append(
            (e.t_us, e.x_px, e.y_px, now[0] - self._origin[1], now[1] - self._origin[2])
        )

    def stop(self) -> None:
        path = self.run_dir / self.filename
        with open(path, "w", encoding="utf-8", newline="\n") as f:
            f.write("t_us,est_x_px,est_y_px,true_x_px,true_y_px\n")
            base = self.time_base.latest
            for t, ex, ey, tx, ty in self.rows:
                t_out = int(base.file_time_us(t)) if base is not None else t
                f.write(f"{t_out},{ex:.6f},{ey:.6f},{tx:.6f},{ty:.6f}\n")
        self.metric("batches", self.batches)
        self.metric("tracked_fraction", self.valid / self.batches if self.batches else 0.0)
        a = np.asarray(self.rows).reshape(-1, 5)
        a = a[np.isfinite(a[:, 3])]
        self.metric("scored", len(a))
        if not len(a):  # no error to report (metrics.json stays valid JSON: no NaN)
            return
        ex = (a[:, 1] - a[:, 3]) * self.ifov_arcsec
        ey = (a[:, 2] - a[:, 4]) * self.ifov_arcsec
        self.metric("rmse_x_arcsec", float(np.sqrt(np.mean(ex**2))))
        self.metric("rmse_y_arcsec", float(np.sqrt(np.mean(ey**2))))
        self.metric("rmse_arcsec", float(np.sqrt(np.mean(ex**2 + ey**2))))
        self.metric("max_error_arcsec", float(np.max(np.hypot(ex, ey))))
