"""Messages between the perception and estimation blocks: batches, frames, stars, estimates."""

from __future__ import annotations

from typing import Any

import numpy as np

from ultrafine.runtime.messages import Message, message


@message
class EventBatch(Message):
    """The events with ``t_start_us <= t < t_end_us`` (EVENT_DTYPE, sorted by time)."""

    t_start_us: int = 0
    t_end_us: int = 0
    width: int = 1280
    height: int = 720
    events: Any = None


@message
class EventFrame(Message):
    """The paper's event frame of a window, stored sparsely: the pixels that saw events.

    Pixel i at (x[i], y[i]) saw count[i] events (on_count[i] of them ON) with mean time
    t_mean_us[i]; the binary frame is 1 exactly at these pixels. ``to_dense()`` gives the
    full image for OpenCV or display.
    """

    t_start_us: int = 0
    t_end_us: int = 0
    width: int = 1280
    height: int = 720
    x: Any = None  # uint16
    y: Any = None  # uint16
    count: Any = None  # uint32
    on_count: Any = None  # uint32
    t_mean_us: Any = None  # float64

    def __len__(self) -> int:
        return 0 if self.x is None else len(self.x)

    def to_dense(self, binary: bool = True) -> np.ndarray:
        img = np.zeros((self.height, self.width), dtype=np.uint8 if binary else np.uint32)
        img[self.y, self.x] = 1 if binary else self.count
        return img


@message
class StarList(Message):
    """Stars detected in one window: sub-pixel centroids and blob statistics.

    ``weight`` is the number of events behind each centroid; ``sigma_major_px`` and
    ``sigma_minor_px`` are the blob's spread along its axes; ``t_mean_us`` is the mean
    time of its events (where the star was, on average, during the window).
    """

    t_start_us: int = 0
    t_end_us: int = 0
    x_px: Any = None
    y_px: Any = None
    weight: Any = None
    n_pixels: Any = None
    sigma_major_px: Any = None
    sigma_minor_px: Any = None
    t_mean_us: Any = None
    rejected: int = 0  # blobs refused as hot pixels or streaks

    def __len__(self) -> int:
        return 0 if self.x_px is None else len(self.x_px)


TRACKER_STATES = ("acquiring", "tracking", "lost")


@message
class TranslationEstimate(Message):
    """Where the star field is now minus where it was at the map origin, in px.

    ``t_us`` is the time the estimate refers to (the mean time of the events behind it,
    not the end of the window). The map origin is where the field was, on average, over
    [origin_start_us, origin_end_us). ``valid`` is false when there is no estimate (state
    acquiring or lost). ``cov_px2`` is the 2x2 covariance of (x_px, y_px).
    """

    valid: bool = False
    x_px: float = 0.0
    y_px: float = 0.0
    cov_px2: Any = None
    state: str = "acquiring"
    origin_t_us: int = 0
    origin_start_us: int = 0  # the window the map was taken from (latency corrected)
    origin_end_us: int = 0
    inliers: int = 0
    residual_px: float = 0.0
    detections: int = 0
    map_stars: int = 0
    roll_rad: float = 0.0
    t_end_us: int = 0  # end of the window the estimate came from


@message
class FilterState(TranslationEstimate):
    """The Kalman filter's state: position (the fields of TranslationEstimate), velocity in
    px/s, and the 4x4 covariance of [px py vx vy]; ``gated`` when the last measurement was
    refused as an outlier."""

    vx_px_s: float = 0.0
    vy_px_s: float = 0.0
    state_cov: Any = None
    gated: bool = False
    gated_total: int = 0


@message
class TrackerMap(Message):
    """What the tracker matched in one window, for display: each map star where the tracker
    puts it on the sensor now (the map plus the fitted translation, px) and, when it was
    matched, the detection it was matched to (``match_*_px``; NaN when unmatched).
    ``t_end_us`` is the end of the window (the StarList's)."""

    t_end_us: int = 0
    state: str = "acquiring"
    x_px: Any = None  # float64 per map star
    y_px: Any = None
    match_x_px: Any = None  # float64, NaN where the map star was not matched
    match_y_px: Any = None
