"""The tracker's map and matches of one window as a message, for display (the monitor)."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.perception import TrackerMap


def tracker_map(
    map_px: np.ndarray,
    t_px: np.ndarray,
    det_px: np.ndarray,
    map_idx: np.ndarray | None,
    det_idx: np.ndarray | None,
    *,
    t_us: int,
    t_end_us: int,
    state: str,
) -> TrackerMap:
    """Map stars at ``map_px + t_px`` on the sensor; map star ``map_idx[k]`` matched to
    detection ``det_idx[k]`` (``None``: nothing matched)."""
    on_sensor = np.asarray(map_px, dtype=float).reshape(-1, 2) + np.asarray(t_px, dtype=float)
    match = np.full_like(on_sensor, np.nan)
    if map_idx is not None and det_idx is not None and len(map_idx):
        match[np.asarray(map_idx)] = np.asarray(det_px, dtype=float)[np.asarray(det_idx)]
    return TrackerMap(
        t_us=t_us,
        t_end_us=t_end_us,
        state=state,
        x_px=on_sensor[:, 0].copy(),
        y_px=on_sensor[:, 1].copy(),
        match_x_px=match[:, 0].copy(),
        match_y_px=match[:, 1].copy(),
    )
