"""Messages between the perception and estimation blocks: batches, frames, stars, estimates."""

from __future__ import annotations

from typing import Any

import numpy as np

from ultrafine.blocks.sensor import SENSOR
from ultrafine.drivers.event_records import EVENT_DTYPE
from ultrafine.runtime.messages import Message, array, message, scalar


@message
class EventBatch(Message):
    """The events with ``t_start_us <= t < t_end_us`` (EVENT_DTYPE, sorted by time)."""

    t_start_us: int = scalar(0, "start of the window (inclusive), sensor time")
    t_end_us: int = scalar(0, "end of the window (exclusive), sensor time")
    width: int = scalar(SENSOR.width_px, "sensor width", unit="px")
    height: int = scalar(SENSOR.height_px, "sensor height", unit="px")
    events: Any = array(EVENT_DTYPE, "(n,)", "the window's events, by time (as EventPacket's)")


@message
class EventFrame(Message):
    """The paper's event frame of a window, stored sparsely: the pixels that saw events.

    Pixel i at (x[i], y[i]) saw count[i] events (on_count[i] of them ON) with mean time
    t_mean_us[i]; the binary frame is 1 exactly at these pixels. ``to_dense()`` gives the
    full image for OpenCV or display.
    """

    t_start_us: int = scalar(0, "start of the window (inclusive)")
    t_end_us: int = scalar(0, "end of the window (exclusive)")
    width: int = scalar(SENSOR.width_px, "sensor width", unit="px")
    height: int = scalar(SENSOR.height_px, "sensor height", unit="px")
    x: Any = array("<u2", "(n,)", "column of each pixel that saw events", unit="px")
    y: Any = array("<u2", "(n,)", "row of each pixel that saw events", unit="px")
    count: Any = array("<u4", "(n,)", "events at the pixel")
    on_count: Any = array("<u4", "(n,)", "ON events at the pixel")
    t_mean_us: Any = array("<f8", "(n,)", "mean time of the pixel's events")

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

    t_start_us: int = scalar(0, "start of the window (inclusive)")
    t_end_us: int = scalar(0, "end of the window (exclusive)")
    x_px: Any = array("<f8", "(n,)", "sub-pixel centroid, column")
    y_px: Any = array("<f8", "(n,)", "sub-pixel centroid, row")
    weight: Any = array("<f8", "(n,)", "events behind the centroid")
    n_pixels: Any = array("<i4", "(n,)", "pixels of the blob")
    sigma_major_px: Any = array("<f8", "(n,)", "the blob's spread along its major axis")
    sigma_minor_px: Any = array("<f8", "(n,)", "the blob's spread along its minor axis")
    t_mean_us: Any = array("<f8", "(n,)", "mean time of the blob's events")
    rejected: int = scalar(0, "blobs refused as hot pixels or streaks")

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

    valid: bool = scalar(False, "an estimate exists (false while acquiring or lost)")
    x_px: float = scalar(0.0, "the field's translation along x since the map origin")
    y_px: float = scalar(0.0, "the field's translation along y since the map origin")
    cov_px2: Any = array("<f8", "(2, 2)", "covariance of (x_px, y_px)")
    state: str = scalar("acquiring", "acquiring, tracking or lost")
    origin_t_us: int = scalar(0, "the map origin's time")
    origin_start_us: int = scalar(0, "start of the window the map was taken from")
    origin_end_us: int = scalar(0, "end of the window the map was taken from")
    inliers: int = scalar(0, "detections matched to map stars")
    residual_px: float = scalar(0.0, "RMS residual of the matched stars")
    detections: int = scalar(0, "stars detected in the window")
    map_stars: int = scalar(0, "stars in the map")
    roll_rad: float = scalar(0.0, "the field's rotation about the boresight")
    t_end_us: int = scalar(0, "end of the window the estimate came from")


@message
class FilterState(TranslationEstimate):
    """The Kalman filter's state: position (the fields of TranslationEstimate), velocity in
    px/s, and the 4x4 covariance of [px py vx vy]; ``gated`` when the last measurement was
    refused as an outlier."""

    vx_px_s: float = scalar(0.0, "the field's velocity along x")
    vy_px_s: float = scalar(0.0, "the field's velocity along y")
    state_cov: Any = array("<f8", "(4, 4)", "covariance of [x y vx vy]", unit="px, px/s")
    gated: bool = scalar(False, "the last measurement was refused as an outlier")
    gated_total: int = scalar(0, "measurements refused so far")


@message
class TrackerMap(Message):
    """What the tracker matched in one window, for display: each map star where the tracker
    puts it on the sensor now (the map plus the fitted translation, px) and, when it was
    matched, the detection it was matched to (``match_*_px``; NaN when unmatched).
    ``t_end_us`` is the end of the window (the StarList's)."""

    t_end_us: int = scalar(0, "end of the window")
    state: str = scalar("acquiring", "the tracker's state")
    x_px: Any = array("<f8", "(m,)", "each map star on the sensor now, column")
    y_px: Any = array("<f8", "(m,)", "each map star on the sensor now, row")
    match_x_px: Any = array("<f8", "(m,)", "the detection matched to it, column; NaN if none")
    match_y_px: Any = array("<f8", "(m,)", "the detection matched to it, row; NaN if none")
