"""``ultrafine inspect FILE``: what an event file holds (format, geometry, counts, times)."""

from __future__ import annotations

import json

import numpy as np

from .reader import open_events


def inspect_file(path, chunk_bytes: int = 1 << 22) -> dict:
    """Summary of an event file, read in one streaming pass."""
    reader = open_events(path, chunk_bytes)
    n = n_on = 0
    t_first = t_last = None
    t_min = t_max = None
    for ev in reader:
        if not len(ev):
            continue
        n += len(ev)
        n_on += int(np.count_nonzero(ev["p"]))
        t = ev["t"]
        if t_first is None:
            t_first = int(t[0])
        t_last = int(t[-1])
        lo, hi = int(t.min()), int(t.max())
        t_min = lo if t_min is None else min(t_min, lo)
        t_max = hi if t_max is None else max(t_max, hi)
    duration = (t_last - t_first) if n else 0
    return {
        "file": str(path),
        "format": reader.format,
        "width": reader.width,
        "height": reader.height,
        "events": n,
        "t_first_us": t_first,
        "t_last_us": t_last,
        "t_min_us": t_min,
        "t_max_us": t_max,
        "duration_s": duration / 1e6,
        "event_rate_hz": (n / (duration / 1e6)) if duration > 0 else None,
        "on_share": (n_on / n) if n else None,
        "off_share": ((n - n_on) / n) if n else None,
    }


def as_text(info: dict) -> str:
    def fmt(v, spec=""):
        return "-" if v is None else format(v, spec)

    rows = [
        ("file", info["file"]),
        ("format", fmt(info["format"])),
        ("geometry", f"{fmt(info['width'])} x {fmt(info['height'])}"),
        ("events", fmt(info["events"], ",")),
        ("t_first_us", fmt(info["t_first_us"], ",")),
        ("t_last_us", fmt(info["t_last_us"], ",")),
        ("duration", f"{info['duration_s']:.6f} s"),
        ("event rate", f"{fmt(info['event_rate_hz'], ',.0f')} ev/s"),
        ("ON / OFF", f"{fmt(info['on_share'], '.1%')} / {fmt(info['off_share'], '.1%')}"),
    ]
    return "".join(f"{k:<12} {v}\n" for k, v in rows)


def main(path, as_json: bool = False) -> str:
    info = inspect_file(path)
    return json.dumps(info, indent=2) + "\n" if as_json else as_text(info)
