"""The live view of a recording: the monitor's snapshot at any time t of an MCAP file.

The ports are found by message type (a recording names ``block.port`` topics, not roles):
StarList, TrackerMap, TranslationEstimate, FilterState, StageCommand, StageState; of the
EventFrame topics the one with the most events is the raw frame and the one with the
fewest the denoised frame. A snapshot at t is what the monitor would have shown then:
the newest message of each kind published by t, the series of the ``window_s`` before.
"""

from __future__ import annotations

import itertools
import json
from bisect import bisect_left, bisect_right
from pathlib import Path
from typing import Any

import numpy as np

import ultrafine.blocks.messages.perception  # noqa: F401 - registers the message types
import ultrafine.blocks.messages.pointing  # noqa: F401
import ultrafine.blocks.messages.stage  # noqa: F401
from ultrafine.blocks.monitor.frame_image import frame_png
from ultrafine.blocks.monitor.snapshot import MonitorInputs, ViewSettings, build_snapshot
from ultrafine.runtime.recording.read import RecordingError, read_messages
from ultrafine.runtime.wire import WireError, decode

ROLES = {
    "ultrafine/StarList": "stars",
    "ultrafine/TrackerMap": "matches",
    "ultrafine/TranslationEstimate": "estimate",
    "ultrafine/FilterState": "state",
    "ultrafine/StageCommand": "command",
    "ultrafine/StageState": "stage",
    "ultrafine/PointingAssessment": "assessment",
}
FRAME = "ultrafine/EventFrame"
MONITOR_PORTS = (
    "batcher.frame median.out detector.stars tracker.map_view tracker.estimate kalman.state "
    "pid.command stage.state self_assessment.assessment"
)


class Track:
    """The messages of one topic in publication order, with their publication times."""

    def __init__(self, topic: str) -> None:
        self.topic = topic
        self.times_us: list[int] = []
        self.msgs: list[Any] = []

    def latest(self, t_us: int) -> Any:
        i = bisect_right(self.times_us, t_us)
        return self.msgs[i - 1] if i else None

    def window(self, t0_us: float, t1_us: int) -> list[Any]:
        return self.msgs[bisect_left(self.times_us, t0_us) : bisect_right(self.times_us, t1_us)]


class RecordedRun:
    """A recording's monitored ports, read and decoded once (RecordingError if unusable)."""

    def __init__(self, path: str | Path, settings: ViewSettings | None = None) -> None:
        self.path = Path(path)
        self.settings = settings or ViewSettings()
        tracks: dict[str, Track] = {}
        types: dict[str, str] = {}
        for rec in read_messages(self.path):
            if rec.type_name != FRAME and rec.type_name not in ROLES:
                continue
            try:
                msg = decode(rec.data)
            except WireError as exc:
                raise RecordingError(f"{self.path}: {rec.topic}: {exc}") from None
            track = tracks.setdefault(rec.topic, Track(rec.topic))
            track.times_us.append(rec.log_time_us)
            track.msgs.append(msg)
            types[rec.topic] = rec.type_name
        self.roles: dict[str, Track] = {}
        for topic, type_name in sorted(types.items()):
            if type_name in ROLES:
                self.roles.setdefault(ROLES[type_name], tracks[topic])
        frames = sorted(
            (t for t in tracks.values() if types[t.topic] == FRAME),
            key=lambda t: -sum(int(np.sum(m.count)) for m in t.msgs if m.count is not None),
        )
        if frames:
            self.roles["frame"] = frames[0]
        if len(frames) > 1:
            self.roles["clean"] = frames[-1]
        if not self.roles:
            raise RecordingError(
                f"{self.path}: none of the ports the monitor shows is recorded (record some "
                f"of: {MONITOR_PORTS})"
            )
        times = [t.times_us for t in self.roles.values() if t.times_us]
        self.start_us = min(t[0] for t in times)
        self.end_us = max(t[-1] for t in times)

    def _latest(self, role: str, t_us: int) -> Any:
        track = self.roles.get(role)
        return None if track is None else track.latest(t_us)

    def _by_window(self, role: str, t_us: int, t_end_us: int | None) -> Any:
        track = self.roles.get(role)
        if track is None:
            return None
        if t_end_us is not None:
            for msg in reversed(track.window(t_us - 2e6, t_us)):
                if msg.t_end_us == t_end_us:
                    return msg
        return track.latest(t_us)

    def inputs_at(self, t_us: int) -> MonitorInputs:
        """What the monitor would have had at graph time ``t_us``."""
        t0 = t_us - self.settings.window_s * 1e6
        stars = self._latest("stars", t_us)
        ref = None if stars is None else stars.t_end_us
        frame = self._by_window("frame", t_us, ref)
        clean = self._by_window("clean", t_us, None if frame is None else frame.t_end_us)
        win = {r: self.roles[r].window(t0, t_us) if r in self.roles else [] for r in ROLES.values()}
        return MonitorInputs(
            now_us=t_us,
            frame=frame,
            clean=clean,
            stars=stars,
            tracker_map=self._by_window("matches", t_us, ref),
            estimate=self._latest("estimate", t_us),
            states=win["state"],
            commands=win["command"],
            stage=win["stage"],
            assessment=self._latest("assessment", t_us),
        )


class RecordingSource:
    """A SnapshotSource (runtime/monitor_server.py) over a RecordedRun: ``?t_s=`` picks the
    time (default: the end of the recording)."""

    def __init__(self, run: RecordedRun) -> None:
        self.run = run
        self._seq = itertools.count(1)

    def _t_us(self, query: dict[str, str]) -> int:
        t_us = int(round(float(query["t_s"]) * 1e6)) if "t_s" in query else self.run.end_us
        return min(max(t_us, self.run.start_us), self.run.end_us)

    def snapshot(self, query: dict[str, str]) -> dict[str, Any]:
        run = self.run
        return build_snapshot(
            run.inputs_at(self._t_us(query)),
            run.settings,
            seq=next(self._seq),
            mode="recording",
            range_s=[run.start_us / 1e6, run.end_us / 1e6],
            recording=run.path.name,
        )

    def snapshot_json(self, query: dict[str, str]) -> bytes:
        return json.dumps(self.snapshot(query), separators=(",", ":")).encode()

    def frame_png(self, query: dict[str, str]) -> bytes | None:
        inputs = self.run.inputs_at(self._t_us(query))
        frame = inputs.frame
        if "key" in query and "frame" in self.run.roles:
            key = int(query["key"])
            frame = next((m for m in self.run.roles["frame"].msgs if m.t_end_us == key), frame)
        if frame is None:
            return None
        clean = self.run._by_window("clean", self._t_us(query), frame.t_end_us)
        return frame_png(frame, clean)
