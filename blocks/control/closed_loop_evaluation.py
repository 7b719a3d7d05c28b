"""Scoring a closed loop: the true residual motion of the image, and what the sensor saw."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.perception import FilterState
from ultrafine.blocks.messages.pointing import PointingTruth
from ultrafine.blocks.messages.stage import StageCommand, StageState
from ultrafine.drivers.stage_models import STATUS_LIMIT_X, STATUS_LIMIT_Y
from ultrafine.runtime.block import Block, Input, on
from ultrafine.runtime.params import Param


class ClosedLoopEvaluation(Block):
    """The residual is where the star field is on the sensor (the simulator's truth, stage
    included) relative to where it was when the map was taken: what stabilisation must
    hold at zero. Over graph time after ``settle_s``:

    ``sigma_x_arcsec``, ``sigma_y_arcsec`` (standard deviation of the true residual, per
    axis), ``sigma_x_measured_arcsec``, ``sigma_y_measured_arcsec`` (of the filter's
    estimate: the paper's measurement, with the event sensor), ``rms_radial_arcsec`` (RMS
    of the radial residual, bias included), ``settle_time_s`` (from the first estimate until
    the residual stays within ``settle_band_arcsec``), ``saturated_fraction`` (stage at a
    travel limit). Writes ``residual.csv``.
    """

    truth = Input(PointingTruth, doc="true translation, stage included")
    estimate = Input(FilterState, doc="the filter the controller uses", required=False)
    command = Input(StageCommand, doc="stage targets", required=False)
    stage = Input(StageState, doc="stage position", required=False)
    ifov_arcsec = Param(4.219, doc="angle of one pixel", unit="arcsec", gt=0)
    settle_s = Param(2.0, doc="statistics start at this graph time", unit="s", min=0)
    settle_band_arcsec = Param(
        10.0, doc="band the residual must stay within to be settled", unit="arcsec", gt=0
    )
    filename = Param("residual.csv", doc="file written in the run folder")

    def start(self) -> None:
        self.origin: np.ndarray | None = None
        self.origin_us = 0
        self.rows: list[np.ndarray] = []
        self.measured: list[tuple[float, float]] = []
        self.limit_samples = self.stage_samples = 0

    @on(estimate)
    def note(self, s: FilterState) -> None:
        if not s.valid:
            return
        if self.origin is None:
            self.origin_us = s.origin_t_us
            self.origin = self._origin_from_rows(s.origin_start_us, s.origin_end_us)
        if s.t_us >= self.settle_s * 1e6:
            self.measured.append((s.x_px, s.y_px))

    def _origin_from_rows(self, t0: int, t1: int) -> np.ndarray:
        if not self.rows:
            return np.zeros(2)
        a = np.concatenate(self.rows)
        inside = (a[:, 0] >= t0) & (a[:, 0] < t1)
        pick = a[inside] if inside.any() else a[-1:]
        return pick[:, 1:3].mean(axis=0)

    @on(truth)
    def record(self, tr: PointingTruth) -> None:
        n = len(tr.times_us)
        cmd, st = self.command.latest, self.stage.latest
        cols = np.column_stack(
            [
                tr.times_us,
                tr.x_px,
                tr.y_px,
                np.full(n, cmd.x_um if cmd else 0.0),
                np.full(n, cmd.y_um if cmd else 0.0),
                tr.stage_x_um,
                tr.stage_y_um,
            ]
        )
        self.rows.append(cols)
        if st is not None:
            self.stage_samples += 1
            self.limit_samples += bool(st.status & (STATUS_LIMIT_X | STATUS_LIMIT_Y))

    def stop(self) -> None:
        a = np.concatenate(self.rows) if self.rows else np.zeros((0, 7))
        origin = self.origin if self.origin is not None else np.zeros(2)
        err = (a[:, 1:3] - origin) * self.ifov_arcsec
        path = self.run_dir / self.filename
        with open(path, "w", encoding="utf-8", newline="\n") as f:
            f.write("t_us,err_x_arcsec,err_y_arcsec,cmd_x_um,cmd_y_um,stage_x_um,stage_y_um\n")
            for row, e in zip(a, err, strict=True):
                f.write(
                    f"{int(row[0])},{e[0]:.4f},{e[1]:.4f},{row[3]:.4f},{row[4]:.4f},"
                    f"{row[5]:.4f},{row[6]:.4f}\n"
                )
        after = a[:, 0] >= self.settle_s * 1e6
        if after.any():
            self.metric("sigma_x_arcsec", float(np.std(err[after, 0])))
            self.metric("sigma_y_arcsec", float(np.std(err[after, 1])))
            self.metric("rms_radial_arcsec", float(np.sqrt(np.mean((err[after] ** 2).sum(1)))))
        if len(self.measured) > 1:
            m = np.asarray(self.measured) * self.ifov_arcsec
            self.metric("sigma_x_measured_arcsec", float(np.std(m[:, 0])))
            self.metric("sigma_y_measured_arcsec", float(np.std(m[:, 1])))
        outside = np.flatnonzero(np.hypot(err[:, 0], err[:, 1]) > self.settle_band_arcsec)
        last_out = a[outside[-1], 0] if outside.size else self.origin_us
        self.metric("settle_time_s", max(last_out - self.origin_us, 0) / 1e6)
        self.metric(
            "saturated_fraction",
            self.limit_samples / self.stage_samples if self.stage_samples else 0.0,
        )
