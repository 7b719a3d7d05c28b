"""The graph's ``record:`` section: which output ports are written to an MCAP recording.

    record:
      path: recording.mcap                 # default; relative paths are inside the run folder
      ports: [detector.stars, tracker.estimate]   # or: all
      flush_s: 1.0                         # at most this much wall time is lost on a crash
      foxglove: false                      # true: also a JSON mirror per port (topic/json)

Shorthands: ``record: [block.port, ...]`` and ``record: all``. ``ultrafine run --record
block.port`` (repeatable, ``all`` for every output) adds ports to it.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ultrafine.runtime.loading.context import LoadContext
from ultrafine.runtime.loading.edges import resolve_outputs

RECORD_KEYS = ("path", "ports", "flush_s", "foxglove")
DEFAULT_PATH = "recording.mcap"
DEFAULT_FLUSH_S = 1.0


@dataclasses.dataclass
class RecordSpec:
    """What to record: output ports, where (relative to the run folder unless absolute), and
    how often the file is brought up to date on disk (wall-clock seconds)."""

    ports: list[tuple[str, str]]
    path: str = DEFAULT_PATH
    flush_s: float = DEFAULT_FLUSH_S
    foxglove: bool = False  # also JSON mirrors of the messages, for Foxglove's plots

    def to_json(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "ports": [f"{b}.{p}" for b, p in self.ports],
            "flush_s": self.flush_s,
            "foxglove": self.foxglove,
        }


def load_record(ld: LoadContext, doc: Any, blocks: dict, extra: list[str]) -> RecordSpec | None:
    """Parse ``record:`` plus the ``--record`` ports; report problems through ``ld.error``."""
    node = doc.get("record")
    if node is None and not extra:
        return None
    line = doc.line("record") if "record" in doc else 1
    path, flush_s, refs, foxglove = DEFAULT_PATH, DEFAULT_FLUSH_S, [], False
    if isinstance(node, dict):
        ld.check_keys(node, RECORD_KEYS, "record")
        path = node.get("path", DEFAULT_PATH)
        if not isinstance(path, str) or not path:
            ld.error(node.line("path"), f"record path must be a file name, got {path!r}")
            path = DEFAULT_PATH
        flush_s = node.get("flush_s", DEFAULT_FLUSH_S)
        if isinstance(flush_s, bool) or not isinstance(flush_s, (int, float)) or flush_s <= 0:
            ld.error(node.line("flush_s"), f"flush_s must be a positive number, got {flush_s!r}")
            flush_s = DEFAULT_FLUSH_S
        foxglove = node.get("foxglove", False)
        if not isinstance(foxglove, bool):
            ld.error(node.line("foxglove"), f"foxglove must be true or false, got {foxglove!r}")
            foxglove = False
        ports = node.get("ports")
        if ports is None:
            ld.error(line, "record needs ports: [block.port, ...] or ports: all")
        refs, line = _as_list(ports), node.line("ports")
    elif node is not None:
        refs = _as_list(node)
    recorded = resolve_outputs(ld, refs + list(extra), blocks, line)
    return RecordSpec(recorded, path, float(flush_s), foxglove)


def _as_list(node: Any) -> list:
    if node is None:
        return []
    return list(node) if isinstance(node, list) else [node]
