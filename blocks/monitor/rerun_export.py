"""A recording's monitored ports as a Rerun .rrd file (``ultrafine view REC --rerun OUT``),
for users of Rerun (https://rerun.io). Needs the optional extra ``rerun`` (rerun-sdk).

Timeline ``graph_time`` (s): ``error/x_arcsec``, ``error/y_arcsec``, ``error/r_arcsec``
(the filter's valid estimates times the IFOV), ``stage/x_um``, ``stage/y_um`` and
``stage/cmd_x_um``, ``stage/cmd_y_um``; ``frame`` (the event frame as PNG) with
``frame/stars`` and ``frame/map`` (points) at each window's end.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ultrafine.blocks.monitor.frame_image import frame_png
from ultrafine.blocks.monitor.recording_view import RecordedRun


class RerunMissing(RuntimeError):
    """rerun-sdk is not installed."""


def _rerun() -> Any:
    try:
        import rerun as rr
    except ImportError:
        raise RerunMissing(
            "--rerun needs rerun-sdk: pip install 'ultrafine[rerun]' (or rerun-sdk)"
        ) from None
    return rr


def export_rrd(run: RecordedRun, out: str | Path) -> int:
    """Write ``out``; return the number of samples logged."""
    rr = _rerun()
    rec = rr.RecordingStream("ultrafine")
    rec.save(str(out))
    scalar = getattr(rr, "Scalars", None) or rr.Scalar  # renamed in rerun 0.23
    n = 0

    def at(t_us: int) -> None:
        if hasattr(rec, "set_time"):
            rec.set_time("graph_time", duration=t_us / 1e6)
        else:  # rerun < 0.23
            rec.set_time_seconds("graph_time", t_us / 1e6)

    ifov = run.settings.ifov_arcsec
    for msg in _msgs(run, "state"):
        if msg.valid:
            at(msg.t_us)
            x, y = msg.x_px * ifov, msg.y_px * ifov
            for name, v in (("x", x), ("y", y), ("r", math.hypot(x, y))):
                rec.log(f"error/{name}_arcsec", scalar(v))
            n += 1
    for name, fields in (("stage", ("x", "y")), ("command", ("cmd_x", "cmd_y"))):
        for msg in _msgs(run, name):
            at(msg.t_us)
            for axis, label in zip(("x", "y"), fields, strict=True):
                rec.log(f"stage/{label}_um", scalar(getattr(msg, f"{axis}_um")))
            n += 1
    for frame in _msgs(run, "frame"):
        at(frame.t_end_us)
        clean = run._by_window("clean", frame.t_end_us, frame.t_end_us)
        rec.log("frame", rr.EncodedImage(contents=frame_png(frame, clean), media_type="image/png"))
        stars = run._by_window("stars", frame.t_end_us, frame.t_end_us)
        if stars is not None and stars.t_end_us == frame.t_end_us and len(stars):
            rec.log("frame/stars", rr.Points2D(list(zip(stars.x_px, stars.y_px, strict=True))))
        tmap = run._by_window("matches", frame.t_end_us, frame.t_end_us)
        if tmap is not None and tmap.t_end_us == frame.t_end_us and len(tmap.x_px):
            rec.log("frame/map", rr.Points2D(list(zip(tmap.x_px, tmap.y_px, strict=True))))
        n += 1
    rec.flush(blocking=True) if _takes_blocking(rec) else rec.flush()
    return n


def _msgs(run: RecordedRun, role: str) -> list[Any]:
    track = run.roles.get(role)
    return [] if track is None else track.msgs


def _takes_blocking(rec: Any) -> bool:
    import inspect

    try:
        return "blocking" in inspect.signature(rec.flush).parameters
    except (TypeError, ValueError):
        return False
