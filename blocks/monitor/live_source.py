"""What the page gets from a running graph: the monitor block's last snapshot and frames.

The block ``publish``es a snapshot and its recent frames (a reference swap, O(1)); the
HTTP threads encode JSON and PNG from it on request and keep the results for the next
client, so the graph's thread does no encoding at all.
"""

from __future__ import annotations

import json
import threading
from typing import Any

from ultrafine.blocks.monitor.frame_image import frame_png
from ultrafine.runtime.monitor_server import Latest


class LiveSource:
    """A SnapshotSource (runtime/monitor_server.py) over the newest published snapshot."""

    def __init__(self) -> None:
        self._latest = Latest()
        self._lock = threading.Lock()  # the caches, between HTTP threads only
        self._json: tuple[int, bytes] | None = None
        self._png: dict[int, bytes] = {}

    def publish(self, snapshot: dict[str, Any], frames: tuple[tuple[int, Any, Any], ...]) -> None:
        """Called by the block: the snapshot and its recent ``(key, frame, clean)``."""
        self._latest.put((snapshot, frames))

    def snapshot_json(self, query: dict[str, str]) -> bytes:
        got = self._latest.get()
        if got is None:
            return b'{"seq": 0, "mode": "live", "waiting": true}'
        snapshot = got[0]
        with self._lock:
            cached = self._json
        if cached is not None and cached[0] == snapshot["seq"]:
            return cached[1]
        body = json.dumps(snapshot, separators=(",", ":")).encode()
        with self._lock:
            self._json = (snapshot["seq"], body)
        return body

    def frame_png(self, query: dict[str, str]) -> bytes | None:
        got = self._latest.get()
        if got is None or not got[1]:
            return None
        frames = got[1]
        key = int(query["key"]) if "key" in query else frames[-1][0]
        match = [f for f in frames if f[0] == key] or [frames[-1]]
        key, frame, clean = match[0]
        with self._lock:
            png = self._png.get(key)
        if png is None:
            png = frame_png(frame, clean)
            with self._lock:
                self._png[key] = png
                for old in sorted(self._png)[:-8]:  # a few, for clients a frame behind
                    del self._png[old]
        return png
