"""The monitor block: a live web page of the pointing loop (docs/monitor.md)."""

from __future__ import annotations

import sys
from collections import deque
from itertools import islice
from typing import Any

from ultrafine.blocks.messages.perception import (
    EventFrame,
    FilterState,
    StarList,
    TrackerMap,
    TranslationEstimate,
)
from ultrafine.blocks.messages.pointing import PointingAssessment
from ultrafine.blocks.messages.stage import StageCommand, StageState
from ultrafine.blocks.monitor.live_source import LiveSource
from ultrafine.blocks.monitor.page import page_html
from ultrafine.blocks.monitor.snapshot import MonitorInputs, ViewSettings, build_snapshot
from ultrafine.runtime.block import Block, BoundInput, Input, every
from ultrafine.runtime.files import write_text_atomic
from ultrafine.runtime.monitor_server import DEFAULT_ADDRESS, MonitorServer
from ultrafine.runtime.params import Param

_KEEP = 4096  # messages an input holds between two snapshots (a 2 kHz loop at 0.5 Hz)


def _by_window(port: BoundInput, t_end_us: int | None) -> Any:
    """The message of ``port``'s history from the window ending at ``t_end_us`` (else the
    newest)."""
    if t_end_us is not None and port.history is not None:
        for msg in reversed(port.history):
            if msg.t_end_us == t_end_us:
                return msg
    return port.latest


class Monitor(Block):
    """Serves a page on ``address:port`` that shows the loop live, at ``rate_hz``: the event
    frame with detected stars, map stars and their matches; the pointing error against time
    with the ``limit_arcsec`` circle and the 3-sigma ellipse of the last ``window_s``; stage
    command and position with its status flags; event rate, noise share, stars, tracker
    state, loop rate, the loop's self-assessed error, per-block handler time and cycle
    slips, link latency; a banner for any hold, fault, lost or limit state. Every input is
    optional and has no handler: arrivals only replace the input's newest message (O(1));
    the timer builds a snapshot, and the HTTP threads only read the last one, so a slow or
    vanished browser never holds up a block. Wire the inputs from the blocks whose output
    they name.
    """

    frame = Input(EventFrame, doc="raw event frame (batcher.frame)", required=False, keep=8)
    clean = Input(EventFrame, doc="the frame after denoising (median.out)", required=False, keep=8)
    stars = Input(StarList, doc="detected stars (detector.stars)", required=False, keep=8)
    matches = Input(
        TrackerMap, doc="map stars and matches (tracker.map_view)", required=False, keep=8
    )
    estimate = Input(TranslationEstimate, doc="the tracker's estimate", required=False)
    state = Input(FilterState, doc="the Kalman filter's state", required=False, keep=_KEEP)
    command = Input(StageCommand, doc="stage targets (pid.command)", required=False, keep=_KEEP)
    stage = Input(StageState, doc="stage position and status", required=False, keep=_KEEP)
    assessment = Input(
        PointingAssessment,
        doc="the loop's estimate of its own error (self_assessment.assessment)",
        required=False,
    )

    rate_hz = Param(4.0, doc="snapshots per second (graph time)", unit="Hz", gt=0, max=50)
    address = Param(DEFAULT_ADDRESS, doc="address the page is served on")
    port = Param(8050, doc="TCP port of the page (0: a free one)", min=0, max=65535)
    window_s = Param(10.0, doc="span of the plots and of the 3-sigma ellipse", unit="s", gt=0)
    ifov_arcsec = Param(4.219, doc="angle of one pixel", unit="arcsec", gt=0)
    limit_arcsec = Param(10.0, doc="radius of the error circle drawn", unit="arcsec", gt=0)
    stale_ms = Param(1000.0, doc="an input silent this long is a fault", unit="ms", gt=0)
    max_points = Param(600, doc="most points per plotted series", min=10, max=100_000)

    def start(self) -> None:
        self.settings = ViewSettings(
            ifov_arcsec=self.ifov_arcsec,
            window_s=self.window_s,
            limit_arcsec=self.limit_arcsec,
            max_points=self.max_points,
            stale_ms=self.stale_ms,
        )
        self.series: dict[str, deque] = {n: deque() for n in ("state", "command", "stage")}
        self.seen = {n: 0 for n in self.series}
        self.min_gap_us = int(self.window_s * 1e6 / self.max_points)
        self.seq = 0
        self.runtime_before: dict[str, Any] | None = None
        self.source = LiveSource()
        self.server = MonitorServer(self.source, page_html(), address=self.address, port=self.port)
        url = self.server.start()  # MonitorServerError: the run stops, naming the address
        write_text_atomic(self.run_dir / "monitor_url.txt", url + "\n")  # polled for
        print(f"ultrafine: monitor at {url}", file=sys.stderr, flush=True)

    def _take(self, name: str, now_us: int, gap_us: int = 0) -> None:
        """Move what ``name`` received since the last snapshot into its series (at most
        one message per ``gap_us``) and forget what is older than the window."""
        port: BoundInput = self._inputs[name]
        new = min(port.count - self.seen[name], len(port.history))
        self.seen[name] = port.count
        buf = self.series[name]
        for msg in reversed(list(islice(reversed(port.history), new))):
            if not buf or msg.t_us - buf[-1].t_us >= gap_us:
                buf.append(msg)
        start_us = now_us - self.window_s * 1e6
        while buf and buf[0].t_us < start_us:
            buf.popleft()

    @every("rate_hz")
    def snapshot(self, t_us: int) -> None:
        """Build the snapshot of now and hand it to the page's server (a reference swap)."""
        now = self.clock.now_us()
        self._take("state", now)
        self._take("command", now, self.min_gap_us)
        self._take("stage", now, self.min_gap_us)
        stars = self.stars.latest
        ref = None if stars is None else stars.t_end_us
        frame = _by_window(self._inputs["frame"], ref)
        clean = _by_window(self._inputs["clean"], None if frame is None else frame.t_end_us)
        runtime = self.runtime_stats()
        self.seq += 1
        inputs = MonitorInputs(
            now_us=now,
            frame=frame,
            clean=clean,
            stars=stars,
            tracker_map=_by_window(self._inputs["matches"], ref),
            estimate=self.estimate.latest,
            states=list(self.series["state"]),
            commands=list(self.series["command"]),
            stage=list(self.series["stage"]),
            assessment=self.assessment.latest,
            runtime=runtime,
            runtime_before=self.runtime_before,
        )
        snap = build_snapshot(inputs, self.settings, seq=self.seq, mode="live")
        self.runtime_before = runtime
        frames = () if frame is None else ((int(frame.t_end_us), frame, clean),)
        self.source.publish(snap, frames)

    def stop(self) -> None:
        server = getattr(self, "server", None)  # None when start failed
        if server is not None:
            server.close()
