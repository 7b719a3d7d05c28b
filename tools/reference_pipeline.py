"""The paper's method written plainly: the peer that benchmarks measure the product against.

Per window of events (Latif et al., sections 4.1-4.3, as a straightforward reader would
write it):

1. a dense binary event frame the size of the sensor (1 where any event fired);
2. OpenCV ``medianBlur`` (3 x 3) to suppress isolated noise;
3. connected components (8-connected) of at least ``min_area_px`` pixels; their centroids
   are the stars;
4. the first window with at least 3 stars is the map; each later window's stars are matched
   to it by nearest neighbour from the last translation, with RANSAC over the candidate pairs
   (each pair proposes a translation, the one most stars agree with wins), then the least
   squares translation over the inliers (the mean of their offsets); while fewer than 3
   stars match, unmatched stars join the map, and stars unmatched for ``drop_after``
   windows leave it;
5. a constant-velocity Kalman filter (filterpy) smooths the translations.

It is only a benchmark peer (``ultrafine bench pipeline``, ``ultrafine bench replay``), not
a block: its speed and accuracy are what the product's perception must beat.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter


@dataclasses.dataclass(frozen=True)
class ReferenceSettings:
    """The peer's few settings (fixed: a reader of the paper would not tune them per file)."""

    min_area_px: int = 3  # a star is "a circular cluster of pixels at least a few wide"
    min_stars: int = 3  # "at least 3 or more stars are present and matched"
    search_px: float = 30.0  # how far from the last translation a star's match is looked for
    inlier_px: float = 1.5  # a star agrees with a translation within this
    drop_after: int = 20  # windows a map star may go unmatched ("no longer visible")
    q_px_s2: float = 100.0  # Kalman process noise (white acceleration)
    r_px: float = 0.3  # Kalman measurement noise
    use_filter: bool = True


class ReferenceTracker:
    """Windows of events in, one translation (px, observed minus map) per window out."""

    def __init__(self, width: int, height: int, settings: ReferenceSettings | None = None):
        self.width, self.height = width, height
        self.s = settings or ReferenceSettings()
        self.frame = np.zeros((height, width), np.uint8)
        self.map_px = np.zeros((0, 2))
        self.misses = np.zeros(0, np.int64)  # windows since each map star was matched
        self.t_px = np.zeros(2)
        self.kf: KalmanFilter | None = None
        self.t_last_us: int | None = None

    def stars(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Centroids (x, y) of the blobs of the window's events at pixels (x, y), by the
        dense-frame method."""
        self.frame[:] = 0
        self.frame[y, x] = 255
        clean = cv2.medianBlur(self.frame, 3)
        n, _labels, stats, centroids = cv2.connectedComponentsWithStats(clean, connectivity=8)
        keep = stats[1:n, cv2.CC_STAT_AREA] >= self.s.min_area_px
        return centroids[1:n][keep]

    def translation(self, stars: np.ndarray) -> np.ndarray | None:
        """The translation of these stars against the map (None: too few match)."""
        if not len(self.map_px):
            if len(stars) >= self.s.min_stars:
                self.map_px, self.misses = stars.copy(), np.zeros(len(stars), np.int64)
                return np.zeros(2)
            return None
        offsets = stars[:, None, :] - self.map_px[None, :, :]  # star k minus map star p
        near = np.linalg.norm(offsets - self.t_px, axis=2) < self.s.search_px
        candidates = offsets[near]
        best, best_in = None, np.zeros(len(stars), bool)
        for t in candidates:  # RANSAC over every candidate pair: a 1-pair model
            inliers = (np.linalg.norm(offsets - t, axis=2) < self.s.inlier_px).any(axis=1)
            if inliers.sum() > best_in.sum():
                best, best_in = t, inliers
        if best is None or best_in.sum() < self.s.min_stars:
            return None
        d = np.linalg.norm(offsets[best_in] - best, axis=2)
        matched = d.argmin(axis=1)
        t = (offsets[best_in][np.arange(best_in.sum()), matched]).mean(axis=0)
        self.misses += 1
        self.misses[matched] = 0
        keep = self.misses <= self.s.drop_after  # stars no longer visible leave the map
        self.map_px, self.misses = self.map_px[keep], self.misses[keep]
        if best_in.sum() < self.s.min_stars + 1:  # few matches: new stars join the map
            new = stars[~best_in] - t
            self.map_px = np.vstack([self.map_px, new])
            self.misses = np.concatenate([self.misses, np.zeros(len(new), np.int64)])
        return t

    def window(self, x: np.ndarray, y: np.ndarray, t_us: int) -> tuple[np.ndarray, bool]:
        """One window (its events' pixels, its end time): the estimate (x, y px) and whether
        it is one."""
        t = self.translation(self.stars(x, y))
        if t is not None:
            self.t_px = t
        if not self.s.use_filter:
            return self.t_px.copy(), t is not None
        if self.kf is None:
            if t is None:
                return self.t_px.copy(), False
            self.kf = self._filter(t)
        else:
            dt = max((t_us - self.t_last_us) / 1e6, 1e-6)
            self.kf.F[0, 2] = self.kf.F[1, 3] = dt
            q = Q_discrete_white_noise(
                2, dt=dt, var=self.s.q_px_s2, block_size=2, order_by_dim=False
            )
            self.kf.predict(Q=q)
            if t is not None:
                self.kf.update(t)
        self.t_last_us = t_us
        return self.kf.x[:2].copy(), True

    def _filter(self, t: np.ndarray) -> KalmanFilter:
        kf = KalmanFilter(dim_x=4, dim_z=2)
        kf.x = np.array([t[0], t[1], 0.0, 0.0])
        kf.F = np.eye(4)
        kf.H = np.eye(2, 4)
        kf.R *= self.s.r_px**2
        kf.P = np.diag([self.s.r_px**2] * 2 + [100.0**2] * 2)
        return kf
