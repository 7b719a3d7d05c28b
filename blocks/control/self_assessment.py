"""The loop's own estimate of its true pointing error, from what it can know on orbit.

The filter's σ (``sigma_*_measured_arcsec``) is the spread of its window estimates: it
does not see what the stage does between and within them (a dither, a stepper's steps,
the controller's lag). In hindsight, once the window that saw a moment has arrived, the
loop knows much more of that moment: where the sky put the image (each window estimate
plus the stage position it saw, interpolated between windows, plus the harmonics the
feed-forward cancels) and where the stage really was (its reports). Their difference is
the image position the stage left uncancelled, at the stage's report rate: ``seen_*``.
Motion faster than the sensor resolves is in no window (the simulated sensor's dark
pixels average out a jitter redrawn every 10 ms); ``unseen_arcsec`` (a gyro's or the
ADCS's figure; 0 by default) is added for it in quadrature. docs/control.md
("Self-assessment") has how well it holds against the truth.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ultrafine.blocks.messages.harmonics import HarmonicModel
from ultrafine.blocks.messages.perception import TranslationEstimate
from ultrafine.blocks.messages.pointing import PointingAssessment
from ultrafine.blocks.messages.stage import StageState
from ultrafine.blocks.messages.stage_history import position_seen, reports_for
from ultrafine.blocks.sensor import SENSOR
from ultrafine.runtime.block import Block, Input, Output, every, on
from ultrafine.runtime.params import Param

_BIN_US = 1_000_000  # the span's sums are kept per second of graph time
_MAX_WAIT_US = 5_000_000  # stage reports no estimate has followed for this long are dropped


class PointingSelfAssessment(Block):
    """Metrics ``sigma_x_self_arcsec``, ``sigma_y_self_arcsec`` (after ``settle_s``, as
    ClosedLoopEvaluation's ``sigma_*_arcsec``), ``self_seen_*_arcsec`` and
    ``self_assessed_fraction`` (the stage reports after ``settle_s`` that lay between two
    valid estimates of one map); the assessment of the last ``span_s``, ``publish_hz``
    times a second."""

    estimate = Input(TranslationEstimate, doc="the tracker's window estimates (unfiltered)")
    stage = Input(StageState, doc="the stage's reported position (sampled)", keep=4096)
    harmonics = Input(
        HarmonicModel, doc="the harmonics fed forward (harmonics.model)", required=False
    )
    assessment = Output(PointingAssessment, doc="the estimated true error of the last span_s")
    pitch_um = Param(SENSOR.pitch_um, doc="pixel pitch: stage um to image px", unit="um", gt=0)
    ifov_arcsec = Param(4.219, doc="angle of one pixel", unit="arcsec", gt=0)
    stage_window_ms = Param(
        0.0,
        doc="the stage position an estimate saw is its mean over this window centred on the "
        "estimate's time (the Kalman filter's stage_window_ms)",
        unit="ms",
        min=0,
    )
    unseen_arcsec = Param(
        0.0,
        doc="per axis, image motion faster than the sensor resolves (a gyro's or the "
        "ADCS's figure), added in quadrature",
        unit="arcsec",
        min=0,
    )
    settle_s = Param(2.0, doc="the metrics start at this graph time", unit="s", min=0)
    span_s = Param(10.0, doc="graph time each published assessment covers", unit="s", gt=0)
    publish_hz = Param(1.0, doc="assessments a second", unit="Hz", gt=0)

    def start(self) -> None:
        self.stage.keep_at_least(reports_for(self.stage_window_ms))
        self.pending: deque[tuple[int, float, float]] = deque()  # stage reports to assess
        self.newest_report_us = -1
        self.last: tuple[int, int, np.ndarray] | None = None  # (t_us, map origin, sky px)
        # sums [n, x, y, x^2, y^2] of the assessed residual per (second of graph time, map
        # origin) for the span, and per map origin since settle_s for the metrics (each
        # map's estimates have their own reference: the spread is pooled within maps);
        # x, y less each map's first residual (precision)
        self.bins: dict[tuple[int, int], np.ndarray] = {}
        self.total: dict[int, np.ndarray] = {}
        self.refs: dict[int, np.ndarray] = {}
        self.reports: dict[int, int] = {}  # stage reports per second
        self.total_reports = 0

    @on(estimate)
    def reconstruct(self, e: TranslationEstimate) -> None:
        """Assess the stage reports since the last estimate: the sky's image position,
        interpolated between the two estimates, less the stage's shift."""
        self._take_stage()
        if not e.valid:
            self.last = None  # nothing is interpolated across a loss of the field
            self._assess_until(e.t_us, None)
            return
        seen_um = position_seen(self.stage.history, e.t_us, self.stage_window_ms, None)
        if seen_um is None:
            return
        sky = np.array([e.x_px, e.y_px]) + seen_um / self.pitch_um  # stage +d: image -d
        last, self.last = self.last, (e.t_us, e.origin_t_us, sky)
        if last is None or last[1] != e.origin_t_us or e.t_us <= last[0]:
            self._assess_until(e.t_us, None)  # a new map: estimates of another origin
            return
        self._assess_until(e.t_us, (last, self.last))

    def _take_stage(self) -> None:
        """Queue the stage reports received since the last call (the input is sampled,
        not reacted to: a 1 kHz stage would wake the block a thousand times a second)."""
        new = []
        for s in reversed(self.stage.history):
            if s.t_us <= self.newest_report_us:
                break
            new.append((s.t_us, s.x_um, s.y_um))
        if not new:
            return
        self.newest_report_us = new[0][0]
        new.reverse()
        self.pending.extend(new)
        for t_us, _, _ in new:
            k = t_us // _BIN_US
            self.reports[k] = self.reports.get(k, 0) + 1
            self.total_reports += t_us >= self.settle_s * 1e6

    def _assess_until(self, t_us: int, between) -> None:
        """Take the queued reports up to ``t_us``; assess those after the earlier of the
        two estimates ``between`` (none: they are dropped unassessed)."""
        n = 0
        while n < len(self.pending) and self.pending[n][0] <= t_us:
            n += 1
        a = np.array([self.pending.popleft() for _ in range(n)], dtype=float).reshape(-1, 3)
        if between is None:
            return
        (t0, origin, sky0), (t1, _, sky1) = between
        a = a[a[:, 0] > t0]
        if not len(a):
            return
        f = ((a[:, 0] - t0) / (t1 - t0))[:, None]
        image = sky0 + f * (sky1 - sky0) - a[:, 1:3] / self.pitch_um
        if self.harmonics.latest is not None:  # the sky's modelled harmonics, fed forward
            image += self.harmonics.latest.positions_px(a[:, 0] / 1e6)
        r = image * self.ifov_arcsec - self.refs.setdefault(origin, image[0] * self.ifov_arcsec)
        rows = np.column_stack([np.ones(len(r)), r, np.square(r)])
        t = a[:, 0].astype(np.int64)
        keys = t // _BIN_US
        for k in np.unique(keys):
            key = (int(k), origin)
            self.bins[key] = self.bins.get(key, 0.0) + rows[keys == k].sum(0)
        self.total[origin] = self.total.get(origin, 0.0) + rows[t >= self.settle_s * 1e6].sum(0)

    def _assessment(
        self, per_map: list[np.ndarray], reports: int, t_us: int, span_s: float
    ) -> PointingAssessment | None:
        """The assessment from each map's sums: the spread pooled within the maps."""
        n = sum(s[0] for s in per_map)
        if n < 2:
            return None
        within = sum(s[3:5] - np.square(s[1:3]) / s[0] for s in per_map if s[0])
        seen = np.sqrt(np.maximum(within / n, 0.0))
        total = np.sqrt(np.square(seen) + self.unseen_arcsec**2)
        return PointingAssessment(
            t_us=t_us,
            span_s=span_s,
            sigma_x_self_arcsec=float(total[0]),
            sigma_y_self_arcsec=float(total[1]),
            seen_x_arcsec=float(seen[0]),
            seen_y_arcsec=float(seen[1]),
            unseen_arcsec=self.unseen_arcsec,
            assessed_fraction=float(min(n / reports, 1.0)) if reports else 0.0,
        )

    @every("publish_hz")
    def publish(self, t_us: int) -> None:
        self._take_stage()
        self._assess_until(t_us - _MAX_WAIT_US, None)  # no estimates at all: bounded memory
        first = (t_us - int(self.span_s * 1e6)) // _BIN_US
        self.bins = {key: v for key, v in self.bins.items() if key[0] >= first}
        self.reports = {k: v for k, v in self.reports.items() if k >= first}
        per_map: dict[int, np.ndarray] = {}
        for (_, origin), sums in self.bins.items():
            per_map[origin] = per_map.get(origin, 0.0) + sums
        a = self._assessment(list(per_map.values()), sum(self.reports.values()), t_us,
                             self.span_s)  # fmt: skip
        if a is not None:
            self.assessment.publish(a)

    def stop(self) -> None:
        a = self._assessment(list(self.total.values()), self.total_reports,
                             self.clock.now_us(), 0.0)  # fmt: skip
        if a is None:
            return
        self.metric("sigma_x_self_arcsec", a.sigma_x_self_arcsec)
        self.metric("sigma_y_self_arcsec", a.sigma_y_self_arcsec)
        self.metric("self_seen_x_arcsec", a.seen_x_arcsec)
        self.metric("self_seen_y_arcsec", a.seen_y_arcsec)
        self.metric("self_assessed_fraction", a.assessed_fraction)
