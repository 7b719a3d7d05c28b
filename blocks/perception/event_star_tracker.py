"""Perception core v2: the star field's translation from the events themselves, per event."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.events import EVENT_DTYPE
from ultrafine.blocks.messages.perception import EventBatch, FilterState, TrackerMap
from ultrafine.blocks.messages.stage import StageState
from ultrafine.blocks.perception.batch_kernels import first_at_or_after
from ultrafine.blocks.perception.event_core import CoreSettings, TrackerCore
from ultrafine.blocks.perception.event_stage import StageShift
from ultrafine.blocks.perception.tracker_view import tracker_map
from ultrafine.blocks.sensor import SENSOR
from ultrafine.runtime.block import Block, Input, Output, on
from ultrafine.runtime.params import Param

# a stage that moved less than this within the sensor's lag cannot fake a step
STAGE_STILL_PX = 1.0


class EventStarTracker(Block):
    """Hot pixels, star detection, association and the Kalman filter in one pass over each
    tick's new events (``event_core.py``): the translation at the newest event's time, its
    velocity and covariance. A sliding window costs what its new events cost: events a
    batch shares with the previous one are skipped. The map is born from the events (no
    per-window blobs needed: a faint star adds up over ``memory_ms``); an attitude step
    restarts the filter at the new position with zero velocity. States ``acquiring`` (no
    map origin yet), ``tracking``, ``lost`` (fewer than ``min_stars`` stars seen lately).
    Metrics ``<name>_jumps`` (steps re-acquired) and ``<name>_hot_pixel_events``.
    """

    events = Input(EventBatch, doc="event windows (tiling or sliding) in time order")
    stage = Input(StageState, doc="the stage's reported position (closed loop): its image shift "
                  "is taken out of each event, so the filter follows the field's own motion "
                  "and the estimate is the image's", required=False, keep=512)  # fmt: skip
    state = Output(FilterState, doc="translation (px), velocity (px/s) and covariance")
    map_view = Output(TrackerMap, doc="map stars on the sensor and which saw events (when wired)")
    gate_px = Param(5.0, doc="how far from its star an event is taken as the star's", unit="px",
                    gt=0.5, max=20)  # fmt: skip
    q_px2_s3 = Param(20.0, doc="process noise (white acceleration) in a steady hold",
                     unit="px^2/s^3", gt=0)  # fmt: skip
    q_max_px2_s3 = Param(2.0e3, doc="most process noise, while the events show the field "
                         "outrunning the model", unit="px^2/s^3", gt=0)  # fmt: skip
    velocity_tau_ms = Param(5000.0, doc="a velocity the events stop confirming decays with this "
                            "time constant (no drift in a hold)", unit="ms", gt=0)  # fmt: skip
    memory_ms = Param(100.0, doc="how long events of no star are kept to find new stars",
                      unit="ms", gt=1, max=5000)  # fmt: skip
    confirm_events = Param(20, doc="events a new star needs before it steers the estimate", min=3)
    drop_ms = Param(1000.0, doc="a star silent this long leaves the map", unit="ms", gt=0)
    min_stars = Param(3, doc="stars seen lately needed for a valid estimate", min=1)
    search_px = Param(200.0, doc="how far a step is searched for", unit="px", gt=0)
    edge_margin_px = Param(5.0, doc="stars this close to the edge do not steer (the edge cuts "
                           "them)", unit="px", min=0)  # fmt: skip
    hot_min_rate_hz = Param(20.0, doc="slowest rate a hot pixel can have", unit="Hz", gt=0)
    hot_ratio = Param(8.0, doc="how much faster than its busiest neighbour a hot pixel fires",
                      gt=1)  # fmt: skip
    max_stars = Param(60, doc="most stars in the map", min=3, max=64)
    tick_ms = Param(10.0, doc="a longer window is worked through in ticks this long (the "
                    "once-a-tick work: origin, new stars, steps)", unit="ms", gt=0.1, max=1000)
    latency_ms = Param(0.0, doc="how far event centroids lag the star (a ground calibration): "
                       "estimates are stamped this much earlier", unit="ms", min=0)  # fmt: skip
    pitch_um = Param(SENSOR.pitch_um, doc="pixel pitch: stage um to image px", unit="um", gt=0)
    origin_after_s = Param(0.0, doc="take the map origin only after this graph time", unit="s",
                           min=0)  # fmt: skip

    def start(self) -> None:
        self.core: TrackerCore | None = None
        self._done_us = -1  # events before this were processed by an earlier tick
        self.jumps = 0
        self.warned = False  # events off the sensor were named
        self.shift = StageShift(self.pitch_um)

    def _setup(self, b: EventBatch) -> None:
        names = CoreSettings.__dataclass_fields__.keys() - {"width", "height"}
        settings = CoreSettings(width=b.width, height=b.height,
                                **{n: getattr(self, n) for n in names})  # fmt: skip
        self.core = TrackerCore(settings, origin_after_us=int(self.origin_after_s * 1e6))

    @on(events)
    def track(self, b: EventBatch) -> None:
        core = self.core
        if core is None or (core.s.width, core.s.height) != (b.width, b.height):
            self._setup(b)
            core = self.core
        ev = b.events
        if ev is not None and len(ev):
            first = first_at_or_after(ev["t"], self._done_us) if self._done_us >= 0 else 0
            ev = ev[first:]
        else:
            ev = ev[:0] if ev is not None else np.zeros(0, EVENT_DTYPE)
        since_us = max(self._done_us, b.t_start_us)
        self._done_us = max(self._done_us, b.t_end_us)
        outside = core.outside_events
        # contiguous columns for the compiled loop (a few percent faster on steps-s1 than
        # reading the record array's strided fields, the copies included)
        column = np.ascontiguousarray
        x, y, p, t = column(ev["x"]), column(ev["y"]), column(ev["p"]), column(ev["t"])
        # a long window is worked through in ticks of at most tick_ms, so that what the
        # tracker does once a tick (the origin, new stars, steps) does not depend on it
        tick_us = int(self.tick_ms * 1000)
        ends, cuts = [b.t_end_us], [t.size]
        if b.t_end_us - since_us > tick_us:
            ends = list(range(since_us + tick_us, b.t_end_us, tick_us)) + ends
            cuts = np.searchsorted(t, ends[:-1]).tolist() + cuts
        self.shift.take(self.stage.history)
        lag_us = int(round(self.latency_ms * 1000))
        # an event's light fell latency_ms before its time: the stage's shift then
        shx, shy = self.shift.shift_px(t - lag_us) if self.shift.known else (None, None)
        lo, jumped = 0, False
        for end, hi in zip(ends, cuts, strict=True):
            if shx is None:
                r = core.tick(x[lo:hi], y[lo:hi], p[lo:hi], t[lo:hi], end)
            else:
                core.stage_px = self.shift.at(end - lag_us)
                recent = self.shift.at(end) - self.shift.at(end - lag_us - tick_us)
                core.stage_moved = bool(np.abs(recent).max() > STAGE_STILL_PX)
                r = core.tick(x[lo:hi], y[lo:hi], p[lo:hi], t[lo:hi], end, shx[lo:hi], shy[lo:hi])
            jumped |= r.jumped
            self.jumps += r.jumped
            lo = hi
        if core.outside_events > outside and not self.warned:
            self._warn_outside(ev, b)
        if core.acquiring:
            state = "acquiring"
        else:
            state = "tracking" if r.valid else "lost"
        stamp = r.t_us - lag_us
        origin = core.origin_t_us - lag_us if core.origin_t_us is not None else 0
        self.state.publish(
            FilterState(
                t_us=stamp,
                valid=r.valid,
                x_px=float(r.x_px + core.stage_px[0]),  # the image's: the field's + the stage's
                y_px=float(r.y_px + core.stage_px[1]),
                cov_px2=r.cov[:2, :2].copy(),
                state=state,
                origin_t_us=origin,
                origin_start_us=core.origin_window_us[0] - lag_us,
                origin_end_us=core.origin_window_us[1] - lag_us,
                inliers=r.stars_seen,
                residual_px=core.event_spread_px,
                detections=r.assigned + r.free,
                map_stars=r.map_stars,
                t_end_us=b.t_end_us,
                vx_px_s=float(r.vx_px_s),
                vy_px_s=float(r.vy_px_s),
                state_cov=r.cov,
                gated=jumped,
                gated_total=self.jumps,
            )
        )
        if self.map_view.connected:  # for display only: no work when nobody looks
            m, seen = core.map_on_sensor()
            self.map_view.publish(tracker_map(m, np.zeros(2), m, seen, seen, t_us=b.t_end_us,
                                              t_end_us=b.t_end_us, state=state))  # fmt: skip

    def _warn_outside(self, ev, b: EventBatch) -> None:
        """Name, once, events off the sensor the stream declares (a recording whose header
        gives another geometry than its events): the tracker drops and counts them."""
        bad = ev[(ev["x"] >= b.width) | (ev["y"] >= b.height)][0]
        self.warn(f"events outside the {b.width} x {b.height} sensor the stream declares "
                  f"(first: x={int(bad['x'])}, y={int(bad['y'])} at t={int(bad['t'])} us): "
                  "dropped and counted")  # fmt: skip
        self.warned = True

    def stop(self) -> None:
        self.metric(f"{self.name}_jumps", self.jumps)
        if self.core is not None:
            self.metric(f"{self.name}_outside_events", self.core.outside_events)
            self.metric(f"{self.name}_hot_pixel_events", int(self.core.hot_events))
