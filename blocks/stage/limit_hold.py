"""Fault row 4: an axis that sits at its travel limit too long is held there, and the
stage asks to be re-centred.

Both stage blocks (SimulatedStage, CanStage) use it: given each tick's limit flags it
says which axes are held (at the limit for ``hold_ms``: targets beyond it are no longer
pushed), counts the holds (``<name>_limit_holds``) and raises the re-centre request
(``STATUS_RECENTRE`` and ``<name>_recentre_requests``): the stage can correct no further
that way, so the spacecraft's attitude control should offload it (slew by the stage's
offset while the stage moves back), or an operator decides. A target back inside the
travel releases the hold and the request on the next tick.
"""

from __future__ import annotations

from collections.abc import Callable

from ultrafine.drivers.stage_models import (
    STATUS_HOLD,
    STATUS_LIMIT_X,
    STATUS_LIMIT_Y,
    STATUS_RECENTRE,
)


class LimitHold:
    """Per axis: since when at the limit, and whether held."""

    def __init__(self, name: str, hold_ms: float, warn: Callable[[str], None], metric) -> None:
        self.name, self.hold_us = name, hold_ms * 1000
        self._warn, self._metric = warn, metric
        self._since: list[int | None] = [None, None]
        self.held = [False, False]
        self.holds = 0

    def watch(self, t_us: int, status: int) -> int:
        """Update with this tick's status; return it with HOLD and RECENTRE as due."""
        for axis, bit in enumerate((STATUS_LIMIT_X, STATUS_LIMIT_Y)):
            if not status & bit:
                self._since[axis], self.held[axis] = None, False
                continue
            since = self._since[axis]
            if since is None:
                self._since[axis] = since = t_us
            if not self.held[axis] and t_us - since >= self.hold_us:
                self.held[axis] = True
                self.holds += 1
                self._metric(f"{self.name}_limit_holds", self.holds)
                self._metric(f"{self.name}_recentre_requests", self.holds)
                self._warn(
                    f"{self.name}: axis {'xy'[axis]} at its travel limit for "
                    f"{(t_us - since) / 1000:.0f} ms: held there, not pushed on; "
                    "re-centre requested (attitude offload)"
                )
        return status | (STATUS_HOLD | STATUS_RECENTRE if any(self.held) else 0)

    def limit(self, target: list[float], travel_um: float, here: list[float]) -> list[float]:
        """``target`` with each held axis kept at ``here`` when it points beyond the travel."""
        return [
            here[a] if self.held[a] and abs(target[a]) >= travel_um else target[a] for a in (0, 1)
        ]
