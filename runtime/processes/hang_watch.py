"""Fault matrix row 12: a child process that is alive but makes no progress (hung).

Each child's worker sends a heartbeat on its status pipe (``progress`` events, every
``heartbeat_s``) with the scheduler's progress count (passes of its loop, at least one
every 50 ms even when idle, plus work items run) and the block handler running, if any. The
supervisor keeps one ``Heartbeat`` per child: when the count has not moved for
the process's ``hang_timeout_s`` (a handler stuck, a loop blocked, or no heartbeat at
all: the whole interpreter stopped), the child is hung; the supervisor kills it and
restarts it under its ``restarts`` policy, as if it had died. A child that said it is
stopping (its run ended) is not watched: the supervisor's own stop has its grace period.
Plain logic, times passed in.
"""

from __future__ import annotations

from typing import Any

HEARTBEAT_S = 0.5  # without a hang timeout: the progress line's rate
WATCHED_HEARTBEAT_S = 0.1  # with one


def heartbeat_s(hang_timeout_s: float | None) -> float:
    """The heartbeat period a child is told to use."""
    if hang_timeout_s is None:
        return HEARTBEAT_S
    return min(WATCHED_HEARTBEAT_S, hang_timeout_s / 5)


class Heartbeat:
    """What one child's heartbeats say, and since when it has made no progress."""

    def __init__(self) -> None:
        self.count: int | None = None
        self.changed_s: float | None = None  # last progress (supervisor's monotonic s)
        self.current: list[Any] | None = None  # [block, handler, running s] at the last beat
        self.stopping = False

    def started(self, now_s: float) -> None:
        """The child was told to go: from now on it must make progress."""
        self.changed_s = now_s

    def beat(self, event: dict[str, Any], now_s: float) -> None:
        """A ``progress`` event arrived (the reader thread)."""
        self.current = event.get("current")
        self.stopping = self.stopping or bool(event.get("stopping"))
        count = event.get("progress")
        if count != self.count:
            self.count = count
            self.changed_s = now_s

    def hung(self, now_s: float, timeout_s: float | None) -> str | None:
        """Why the child counts as hung at ``now_s`` (None: it does not, or is not watched)."""
        if timeout_s is None or self.changed_s is None or self.stopping:
            return None
        stalled_s = now_s - self.changed_s
        if stalled_s < timeout_s:
            return None
        if self.current:
            block, handler, running_s = self.current
            where = f"block {block!r} stuck in {handler} ({running_s:.1f} s at the last heartbeat)"
        else:
            where = "no block handler running"
        return f"hung: no progress for {stalled_s:.1f} s (hang_timeout_s {timeout_s:g}); {where}"
