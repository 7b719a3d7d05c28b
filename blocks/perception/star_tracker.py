"""The associator/tracker: a map of stars and the star field's translation against it."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.perception import StarList, TrackerMap, TranslationEstimate
from ultrafine.blocks.perception.matching import best_translation
from ultrafine.blocks.perception.tracker_view import tracker_map
from ultrafine.blocks.sensor import SENSOR
from ultrafine.runtime.block import Block, Input, Output, on
from ultrafine.runtime.messages import take_rows
from ultrafine.runtime.params import Param


class StarTracker(Block):
    """Paper section 4.2, made robust. The first window with ``min_stars`` stars becomes
    the map and the origin. Each window, stars are matched to the map from the predicted
    motion (nearest neighbour within ``gate_px``); translation hypotheses are scored
    RANSAC-style and the inliers give a weighted least-squares translation with its
    covariance. When fewer than ``add_below`` map stars match, detected but untracked stars
    join the map; stars unmatched in ``drop_after`` windows that gave an estimate, or
    predicted off the sensor, leave it (a dark field keeps its map). States: ``acquiring``
    (no map yet), ``tracking``, ``lost`` (no match for ``lost_after`` windows). When the
    prediction finds nothing (a jump), the window is searched again within ``search_px``,
    so tracking resumes in the same window.
    """

    stars = Input(StarList, doc="detected stars")
    estimate = Output(TranslationEstimate, doc="translation of the star field (px)")
    map_view = Output(
        TrackerMap, doc="map stars on the sensor and their matches, for display (when wired)"
    )
    min_stars = Param(3, doc="matched stars needed for an estimate", min=1)
    gate_px = Param(6.0, doc="how far from its prediction a star is looked for", unit="px", gt=0)
    search_px = Param(200.0, doc="how far a lost or jumping field is searched", unit="px", gt=0)
    inlier_px = Param(
        1.5, doc="largest distance of an inlier from the fitted translation", unit="px", gt=0
    )
    add_below = Param(5, doc="add untracked stars while fewer than this many match", min=1)
    drop_after = Param(20, doc="windows a map star may go unmatched", min=1)
    lost_after = Param(5, doc="windows without an estimate before the state is lost", min=1)
    centroid_sigma_px = Param(0.05, doc="centroid noise floor for the covariance", unit="px", gt=0)
    latency_ms = Param(
        0.0,
        doc="how far event centroids lag the star (the sensor's "
        "low-light latency, calibrated on the ground): estimates are stamped "
        "this much earlier than their events' mean time",
        unit="ms",
        min=0,
    )
    origin_after_s = Param(
        0.0,
        doc="take the map origin only after this graph time (let the "
        "sensor settle after switch-on)",
        unit="s",
        min=0,
    )
    max_stars = Param(
        60, doc="most detections used, and most stars in the map (the brightest)", min=3, max=500
    )
    width_px = Param(SENSOR.width_px, doc="sensor width: stars beyond it left", unit="px", min=1)
    height_px = Param(SENSOR.height_px, doc="sensor height", unit="px", min=1)

    def start(self) -> None:
        self.map = np.zeros((0, 2))
        self.misses = np.zeros(0, dtype=np.int64)
        self.state = "acquiring"
        self.t_est = np.zeros(2)
        self.v_est = np.zeros(2)
        self.t_last_us: int | None = None
        self.origin_t_us = 0
        self.origin_window = (0, 0)
        self.failures = 0
        self.windows = self.estimates = self.reacquired = 0

    @on(stars)
    def track(self, s: StarList) -> None:
        self.windows += 1
        if len(s) > self.max_stars:  # the brightest: a smeared or flashing window makes many
            keep = np.sort(np.argsort(-s.weight, kind="stable")[: self.max_stars])
            s = take_rows(s, keep)
        det = np.column_stack([s.x_px, s.y_px]) if len(s) else np.zeros((0, 2))
        if self.state == "acquiring":
            self._acquire(s, det)
            return
        dt_s = 0.0 if self.t_last_us is None else (s.t_end_us - self.t_last_us) / 1e6
        t_pred = self.t_est + self.v_est * dt_s
        gate = self.gate_px if self.state == "tracking" else self.search_px
        m = best_translation(
            det, s.weight, self.map, t_pred, gate, self.inlier_px, self.centroid_sigma_px
        )
        if gate < self.search_px and self._weak(m, s):
            # few of the stars that should be there matched: a jump? search wider and keep
            # whichever explains more events
            wide = best_translation(
                det,
                s.weight,
                self.map,
                t_pred,
                self.search_px,
                self.inlier_px,
                self.centroid_sigma_px,
            )
            if wide is not None and (m is None or wide.score > m.score):
                m = wide
        if m is None or m.map_idx.size < self.min_stars:
            self._fail(s, det)
            return
        if self.state == "lost":
            self.reacquired += 1
        self._accept(s, det, m)

    def _stamp(self, t_mean_us: float) -> int:
        return int(round(t_mean_us - self.latency_ms * 1000))

    def _acquire(self, s: StarList, det: np.ndarray) -> None:
        if det.shape[0] < self.min_stars or s.t_start_us < self.origin_after_s * 1e6:
            self._publish(s, False, det.shape[0])
            return
        self.map, self.misses = det.copy(), np.zeros(det.shape[0], dtype=np.int64)
        self.state = "tracking"
        self.origin_t_us = self._stamp(np.average(s.t_mean_us, weights=s.weight))
        self.origin_window = (self._stamp(s.t_start_us), self._stamp(s.t_end_us))
        self.t_est, self.v_est, self.t_last_us = np.zeros(2), np.zeros(2), s.t_end_us
        self.estimates += 1
        every = np.arange(det.shape[0])
        self._show(s, det, every, every)
        cov = np.eye(2) * self.centroid_sigma_px**2 / det.shape[0]
        self._publish(s, True, det.shape[0], self.origin_t_us, cov, det.shape[0], 0.0)

    def _accept(self, s: StarList, det: np.ndarray, m) -> None:
        t_mean = float(np.average(s.t_mean_us[m.det_idx], weights=s.weight[m.det_idx]))
        if self.t_last_us is not None and s.t_end_us > self.t_last_us:
            v_new = (m.t - self.t_est) / ((s.t_end_us - self.t_last_us) / 1e6)
            self.v_est = 0.5 * self.v_est + 0.5 * v_new
        self.t_est, self.t_last_us = m.t, s.t_end_us
        self.state, self.failures = "tracking", 0
        self.misses += 1
        self.misses[m.map_idx] = 0
        self._show(s, det, m.map_idx, m.det_idx)
        self._maintain(det, m)
        self.estimates += 1
        self._publish(
            s, True, det.shape[0], self._stamp(t_mean), m.cov, m.map_idx.size, m.residual_px
        )

    def _weak(self, m, s: StarList) -> bool:
        """Whether the match near the prediction leaves doubt: too few stars, or most of
        the window's events unexplained (after a jump, leftovers where the stars were can
        match near the prediction while the bright blobs are elsewhere)."""
        if m is None or m.map_idx.size < self.min_stars:
            return True
        return m.map_idx.size < 0.7 * self._expected_in_view() and m.score < 0.6 * float(
            np.sum(s.weight)
        )

    def _expected_in_view(self) -> int:
        on = self.map + self.t_est
        inside = (on[:, 0] > 5) & (on[:, 0] < self.width_px - 5)
        return int((inside & (on[:, 1] > 5) & (on[:, 1] < self.height_px - 5)).sum())

    def _maintain(self, det: np.ndarray, m) -> None:
        keep = self.misses <= self.drop_after
        on_sensor = self.map + self.t_est
        keep &= (
            (on_sensor[:, 0] > -2)
            & (on_sensor[:, 0] < self.width_px + 1)
            & (on_sensor[:, 1] > -2)
            & (on_sensor[:, 1] < self.height_px + 1)
        )
        if m.map_idx.size < self.add_below:
            matched = np.zeros(det.shape[0], dtype=bool)
            matched[m.det_idx] = True
            untracked = np.flatnonzero(~matched)
            if untracked.size:
                gap = (det[untracked, None, :] - self.t_est) - self.map[None, :, :]
                far = (gap**2).sum(axis=2).min(axis=1) > (3 * self.inlier_px) ** 2
                new = det[untracked[far]] - self.t_est
                new = new[: max(self.max_stars - int(keep.sum()), 0)]  # the map stays bounded
                self.map = np.vstack([self.map[keep], new])
                self.misses = np.concatenate([self.misses[keep], np.zeros(len(new), np.int64)])
                return
        self.map, self.misses = self.map[keep], self.misses[keep]

    def _fail(self, s: StarList, det: np.ndarray) -> None:
        # no misses counted: a window without an estimate says nothing of which stars left.
        # Counted, 40 dark windows of the realistic exposure dropped all but the 4 stars the
        # first weak estimate back matched, and the rest joined the map again at its biased
        # translation: the loop held the field 0.3 px off for good (seed 1, 495 s)
        self.failures += 1
        if self.failures >= self.lost_after:
            self.state = "lost"
        self._show(s, det, None, None)
        self._publish(s, False, det.shape[0])

    def _show(self, s: StarList, det: np.ndarray, map_idx, det_idx) -> None:
        if self.map_view.connected:  # for display only: no work when nobody looks
            self.map_view.publish(
                tracker_map(
                    self.map,
                    self.t_est,
                    det,
                    map_idx,
                    det_idx,
                    t_us=s.t_end_us,
                    t_end_us=s.t_end_us,
                    state=self.state,
                )
            )

    def _publish(
        self,
        s: StarList,
        valid: bool,
        detections: int,
        t_us: int | None = None,
        cov=None,
        inliers: int = 0,
        residual: float = 0.0,
    ) -> None:
        t = self.t_est if valid else np.zeros(2)
        self.estimate.publish(
            TranslationEstimate(
                t_us=t_us if t_us is not None else s.t_end_us,
                valid=valid,
                x_px=float(t[0]),
                y_px=float(t[1]),
                cov_px2=cov if cov is not None else np.full((2, 2), np.nan),
                state=self.state,
                origin_t_us=self.origin_t_us,
                origin_start_us=self.origin_window[0],
                origin_end_us=self.origin_window[1],
                inliers=inliers,
                residual_px=residual,
                detections=detections,
                map_stars=int(self.map.shape[0]),
                t_end_us=s.t_end_us,
            )
        )

    def stop(self) -> None:
        self.metric(f"{self.name}_reacquisitions", self.reacquired)
