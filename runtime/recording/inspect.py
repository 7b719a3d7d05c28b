"""``ultrafine inspect FILE.mcap``: what a recording holds (topics, types, counts, rates)."""

from __future__ import annotations

import json
from pathlib import Path

from ultrafine.runtime.recording.read import read_messages, scan


def inspect_recording(path: str | Path) -> dict:
    """Summary of a recording in one sequential pass (also for a file cut short by a crash)."""
    path = Path(path)
    found = scan(path)
    topics: dict[str, dict] = {}
    for msg in read_messages(path):
        row = topics.get(msg.topic)
        if row is None:
            row = topics[msg.topic] = {
                "topic": msg.topic,
                "type": msg.type_name,
                "version": msg.version,
                "encoding": msg.encoding,
                "messages": 0,
                "bytes": 0,
                "t_first_us": msg.log_time_us,
                "t_last_us": msg.log_time_us,
            }
        row["messages"] += 1
        row["bytes"] += len(msg.data)
        row["t_first_us"] = min(row["t_first_us"], msg.log_time_us)
        row["t_last_us"] = max(row["t_last_us"], msg.log_time_us)
    for row in topics.values():
        span_s = (row["t_last_us"] - row["t_first_us"]) / 1e6
        row["rate_hz"] = (row["messages"] - 1) / span_s if span_s > 0 else None
    firsts = [r["t_first_us"] for r in topics.values()]
    lasts = [r["t_last_us"] for r in topics.values()]
    t_first, t_last = (min(firsts), max(lasts)) if topics else (None, None)
    return {
        "file": str(path),
        "format": "mcap",
        "complete": found.complete,
        "file_bytes": found.size,
        "unreadable_tail_bytes": found.size - found.end if not found.complete else 0,
        "messages": sum(r["messages"] for r in topics.values()),
        "t_first_us": t_first,
        "t_last_us": t_last,
        "duration_s": (t_last - t_first) / 1e6 if topics else 0.0,
        "topics": sorted(topics.values(), key=lambda r: r["topic"]),
    }


def as_text(info: dict) -> str:
    state = (
        "complete (summary and footer)"
        if info["complete"]
        else f"cut short: read up to the last complete chunk, "
        f"{info['unreadable_tail_bytes']} bytes after it unreadable"
    )
    lines = [
        f"file        {info['file']}",
        f"format      MCAP, {state}",
        f"messages    {info['messages']:,}",
        f"duration    {info['duration_s']:.6f} s (log time {info['t_first_us']} .. "
        f"{info['t_last_us']} us)",
        "",
        f"{'topic':<28} {'type':<34} {'messages':>9} {'rate_hz':>9} {'bytes':>12}",
    ]
    for row in info["topics"]:
        rate = "-" if row["rate_hz"] is None else f"{row['rate_hz']:.2f}"
        kind = f"{row['type']} v{row['version']}"
        lines.append(
            f"{row['topic']:<28} {kind:<34} {row['messages']:>9,} {rate:>9} {row['bytes']:>12,}"
        )
    return "\n".join(lines) + "\n"


def main(path: str, as_json: bool = False) -> str:
    """The text ``ultrafine inspect`` prints for a recording (RecordingError if unreadable)."""
    info = inspect_recording(path)
    return json.dumps(info, indent=2) + "\n" if as_json else as_text(info)
