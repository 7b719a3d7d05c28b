"""The live view's snapshot: messages in, JSON out (a pure function, live and recorded alike).

The monitor block (live) and ``ultrafine view`` (a recording) both gather a
:class:`MonitorInputs` (the newest messages of each kind and those of the last
``window_s``) and call :func:`build_snapshot`; the page draws what it returns.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ultrafine.blocks.messages.perception import (
    EventFrame,
    FilterState,
    StarList,
    TrackerMap,
    TranslationEstimate,
)
from ultrafine.blocks.messages.pointing import PointingAssessment
from ultrafine.blocks.messages.stage import StageCommand, StageState
from ultrafine.blocks.monitor.banner import banner, status_flags
from ultrafine.blocks.monitor.error_stats import ellipse_3sigma, rounded, thin


@dataclasses.dataclass
class MonitorInputs:
    """What one snapshot is built from, at graph time ``now_us``. The sequences hold the
    messages of the last ``window_s``, oldest first; ``runtime`` and ``runtime_before`` are
    two ``Block.runtime_stats()`` views (the newest and the one before), or None."""

    now_us: int
    frame: EventFrame | None = None  # the raw event frame
    clean: EventFrame | None = None  # the same window after denoising, if known
    stars: StarList | None = None
    tracker_map: TrackerMap | None = None
    estimate: TranslationEstimate | None = None
    states: Sequence[FilterState] = ()
    commands: Sequence[StageCommand] = ()
    stage: Sequence[StageState] = ()
    assessment: PointingAssessment | None = None  # the loop's self-assessment, newest
    runtime: dict[str, Any] | None = None
    runtime_before: dict[str, Any] | None = None


@dataclasses.dataclass(frozen=True)
class ViewSettings:
    """How a snapshot is drawn: the pixel scale, the plotted span, the error circle."""

    ifov_arcsec: float = 4.219
    window_s: float = 10.0
    limit_arcsec: float = 10.0
    max_points: int = 600
    stale_ms: float = 1000.0


def _events(frame: EventFrame | None) -> int:
    return 0 if frame is None or frame.count is None else int(np.sum(frame.count))


def _frame(inp: MonitorInputs) -> dict[str, Any] | None:
    f = inp.frame
    if f is None:
        return None
    stars, tmap = inp.stars, inp.tracker_map
    return {
        "key": int(f.t_end_us),
        "width": int(f.width),
        "height": int(f.height),
        "t_s": f.t_end_us / 1e6,
        "events": _events(f),
        "stars": [] if stars is None or not len(stars) else _pairs(stars.x_px, stars.y_px),
        "map": [] if tmap is None else _pairs(tmap.x_px, tmap.y_px),
        "matches": [] if tmap is None else _pairs(tmap.match_x_px, tmap.match_y_px),
    }


def _pairs(x: Any, y: Any) -> list[list[float | None]]:
    return [list(p) for p in zip(rounded(x, 2), rounded(y, 2), strict=True)]


def _error(inp: MonitorInputs, cfg: ViewSettings) -> dict[str, Any]:
    valid = [s for s in inp.states if s.valid]
    t = np.array([s.t_us for s in valid], dtype=float) / 1e6
    x = np.array([s.x_px for s in valid], dtype=float) * cfg.ifov_arcsec
    y = np.array([s.y_px for s in valid], dtype=float) * cfg.ifov_arcsec
    keep = thin(np.arange(t.size), cfg.max_points)
    return {
        "t_s": rounded(t[keep], 4),
        "x_arcsec": rounded(x[keep]),
        "y_arcsec": rounded(y[keep]),
        "r_arcsec": rounded(np.hypot(x[keep], y[keep])),
        "ellipse": ellipse_3sigma(x, y),
        "limit_arcsec": cfg.limit_arcsec,
        "within_limit": float(np.mean(np.hypot(x, y) <= cfg.limit_arcsec)) if x.size else None,
    }


def _stage(inp: MonitorInputs, cfg: ViewSettings) -> dict[str, Any]:
    cmd = thin(inp.commands, cfg.max_points)
    st = thin(inp.stage, cfg.max_points)
    last = inp.stage[-1] if inp.stage else None
    return {
        "cmd_t_s": rounded([c.t_us / 1e6 for c in cmd], 4),
        "cmd_x_um": rounded([c.x_um for c in cmd]),
        "cmd_y_um": rounded([c.y_um for c in cmd]),
        "t_s": rounded([s.t_us / 1e6 for s in st], 4),
        "x_um": rounded([s.x_um for s in st]),
        "y_um": rounded([s.y_um for s in st]),
        "status": None if last is None else int(last.status),
        "flags": [] if last is None else status_flags(last.status),
    }


def _loop_hz(states: Sequence[FilterState]) -> float | None:
    if len(states) < 2:
        return None
    span_us = states[-1].t_end_us - states[0].t_end_us
    return (len(states) - 1) / (span_us / 1e6) if span_us > 0 else None


def _health(inp: MonitorInputs) -> dict[str, Any]:
    f, est, a = inp.frame, inp.estimate, inp.assessment
    raw = _events(f)
    span_s = (f.t_end_us - f.t_start_us) / 1e6 if f is not None else 0.0
    clean = inp.clean
    same = clean is not None and f is not None and clean.t_end_us == f.t_end_us
    return {
        "event_rate_hz": raw / span_s if span_s > 0 else None,
        "noise_share": 1.0 - _events(clean) / raw if same and raw else None,
        "stars_detected": None if inp.stars is None else len(inp.stars),
        "stars_tracked": None if est is None else int(est.inliers),
        "map_stars": None if est is None else int(est.map_stars),
        "tracker_state": None if est is None else est.state,
        "loop_hz": _loop_hz(inp.states),
        "gated_total": int(inp.states[-1].gated_total) if inp.states else None,
        "sigma_self_arcsec": None if a is None else [a.sigma_x_self_arcsec, a.sigma_y_self_arcsec],
        "self_span_s": None if a is None else a.span_s,
    }


def _blocks(now: dict | None, before: dict | None) -> dict[str, dict[str, Any]] | None:
    if now is None:
        return None
    old = (before or {}).get("blocks", {})
    rows = {}
    for name, b in now["blocks"].items():
        o = old.get(name, {"calls": 0, "busy_s": 0.0})
        calls = b["calls"] - o["calls"]
        rows[name] = {
            "mean_ms": (b["busy_s"] - o["busy_s"]) / calls * 1e3 if calls > 0 else None,
            "calls": b["calls"],
            "p99_ms": b["p99_ms"],
            "max_ms": b["max_ms"],
            "cycle_slips": b["cycle_slips"],
            "blocked": b["blocked"],
        }
    return rows


def build_snapshot(
    inp: MonitorInputs, cfg: ViewSettings, *, seq: int, mode: str = "live", **extra: Any
) -> dict[str, Any]:
    """The JSON-able snapshot the page draws (``extra`` is added as it is: a recording's
    time range, say)."""
    last = inp.stage[-1] if inp.stage else None
    state = inp.states[-1] if inp.states else None
    runtime = inp.runtime
    snap = {
        "seq": seq,
        "mode": mode,
        "t_s": inp.now_us / 1e6,
        "window_s": cfg.window_s,
        "frame": _frame(inp),  # the series are made JSON-clean by ``rounded``
        "error": _error(inp, cfg),
        "stage": _stage(inp, cfg),
        "health": _finite(_health(inp)),
        "blocks": _finite(_blocks(runtime, inp.runtime_before)),
        "clock": None if runtime is None else runtime["clock"],
        "links": None if runtime is None else (_finite(runtime["links"]) or "n/a"),
        "banner": banner(inp.now_us, inp.estimate, state, last, stale_ms=cfg.stale_ms),
    }
    snap["error"]["ellipse"] = _finite(snap["error"]["ellipse"])
    snap.update(extra)
    return snap


def _finite(value: Any) -> Any:
    """NaN and inf become None (JSON has neither), recursively (small dicts only)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value
