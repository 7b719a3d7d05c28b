"""Fault matrix row 12: when the supervisor restarts a process that died, and when not.

Each process of a graph may say ``restarts: N`` (and ``restart_backoff_s``) under
``processes:``. A child that dies (a crash, SIGKILL, a block that raised) is restarted
at most N times; the k-th restart waits ``restart_backoff_s * 2**(k-1)``. The restarted
child joins the running graph at the first tick from now (the real-time clock goes on),
its blocks start afresh. Meanwhile the others run on; a stage in another process holds
its last absolute target (no commands come), and a CAN stage holds after its command
deadline. A hung child (alive, no progress for ``hang_timeout_s``: runtime/processes/hang_watch.py)
is killed and then counts as a death (``reason: hung`` in its event). Plain logic; the
supervisor does the spawning.
"""

from __future__ import annotations

from typing import Any


class RestartPolicy:
    """Counts restarts per process and says whether (and after how long) to restart."""

    def __init__(self, processes: dict[str, Any]) -> None:
        self.caps = {name: p.restarts for name, p in processes.items()}
        self.backoff_s = {name: p.restart_backoff_s for name, p in processes.items()}
        self.used: dict[str, int] = {name: 0 for name in processes}
        self.events: list[dict[str, Any]] = []  # for run.json: every restart and refusal

    def next_wait_s(self, name: str) -> float | None:
        """Seconds to wait before restarting ``name``; None when its restarts are used up."""
        n = self.used.get(name, 0)
        if n >= self.caps.get(name, 0):
            return None
        return self.backoff_s[name] * 2**n

    def record(
        self, name: str, blocks: list[str], why: str, wait_s: float | None, reason: str = "died"
    ) -> str:
        """Note a death (``reason``: died, or hung and killed) and what is done about it;
        the line to print."""
        if wait_s is None:
            cap = self.caps.get(name, 0)
            what = f"not restarted (restarts used: {self.used.get(name, 0)} of {cap})"
        else:
            self.used[name] += 1
            what = f"restart {self.used[name]} of {self.caps[name]} in {wait_s:.2f} s"
        self.events.append(
            {
                "process": name,
                "blocks": blocks,
                "reason": reason,
                "why": why,
                "restarted": wait_s is not None,
            }
        )
        return f"{why}: {what}"
