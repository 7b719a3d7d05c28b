"""``ultrafine view RECORDING.mcap``: the monitor's page for a recording, with a time slider."""

from __future__ import annotations

import sys
import threading
from pathlib import Path

from ultrafine.blocks.monitor.page import page_html
from ultrafine.blocks.monitor.recording_view import RecordedRun, RecordingSource
from ultrafine.runtime.monitor_server import DEFAULT_ADDRESS, MonitorServer, MonitorServerError
from ultrafine.runtime.recording.read import RecordingError


def serve_recording(
    path: str | Path,
    *,
    address: str = DEFAULT_ADDRESS,
    port: int = 8050,
    rerun: str | None = None,
    stop: threading.Event | None = None,
) -> int:
    """Serve the page for ``path`` until Ctrl-C (or ``stop`` is set); with ``rerun``, write
    a Rerun .rrd file instead. Exit status 0, or 2 with a one-line reason on stderr."""
    try:
        run = RecordedRun(path)
    except RecordingError as exc:
        print(f"ultrafine: {exc}", file=sys.stderr)
        return 2
    if rerun is not None:
        from ultrafine.blocks.monitor.rerun_export import RerunMissing, export_rrd

        try:
            n = export_rrd(run, rerun)
        except RerunMissing as exc:
            print(f"ultrafine: {exc}", file=sys.stderr)
            return 2
        print(f"ultrafine: wrote {rerun} ({n} samples)", file=sys.stderr)
        return 0
    server = MonitorServer(RecordingSource(run), page_html(), address=address, port=port)
    try:
        url = server.start()
    except MonitorServerError as exc:
        print(f"ultrafine: {exc}", file=sys.stderr)
        return 2
    span = (run.end_us - run.start_us) / 1e6
    print(
        f"ultrafine: {run.path.name} ({span:.1f} s; {', '.join(sorted(run.roles))}) at {url}"
        " (Ctrl-C to stop)",
        file=sys.stderr,
        flush=True,
    )
    stop = stop or threading.Event()
    try:
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
    return 0
