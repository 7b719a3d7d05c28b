"""Fault row 13: a stage command's time-to-live (``StageCommand.ttl_ms``).

Both stage blocks (SimulatedStage, CanStage) use it. A command is live while graph time
is before ``t_us + ttl_ms``; ``ttl_ms`` 0 (and anything not a positive number) never
expires. A command that arrives already expired (a link that delivered it late) is
dropped and counted (``<name>_expired_commands``). When the last command taken runs out
with no newer one (a dead, hung or partitioned controller, or a live one that has
nothing to say), the stage holds: its target stops where its ramp had got to at the
expiry, HOLD is set in its status (``<name>_command_ttl_holds`` counts the holds) until
a fresh command is taken, which is obeyed at once. The PID's ``command_ttl_ms`` sets
the TTL well beyond its resend period, so commands that arrive in time change nothing.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ultrafine.blocks.messages.stage import StageCommand
from ultrafine.drivers.stage_models import STATUS_HOLD


def expiry_us(cmd: StageCommand) -> int | None:
    """The graph time (us) at which ``cmd`` is dead; None when it never expires."""
    ttl_ms = cmd.ttl_ms
    if not (isinstance(ttl_ms, (int, float)) and math.isfinite(ttl_ms) and ttl_ms > 0):
        return None
    return cmd.t_us + int(round(ttl_ms * 1000))


class CommandTtl:
    """The TTL of the last command taken, and the expired commands dropped on arrival."""

    def __init__(self, name: str, warn: Callable[[str], None], metric) -> None:
        self.name, self._warn, self._metric = name, warn, metric
        self.expires_us: int | None = None  # the last taken command's; None: none, or no TTL
        self.holding = False
        self.expired = 0  # dropped on arrival
        self.holds = 0  # times the last command ran out

    def arrived(self, cmd: StageCommand, now_us: int) -> bool:
        """False (dropped and counted) when ``cmd`` is already dead at ``now_us``."""
        dead_us = expiry_us(cmd)
        if dead_us is None or now_us < dead_us:
            return True
        self.expired += 1
        if self.expired == 1:
            self._warn(
                f"a command {now_us - cmd.t_us} us old arrived after its time-to-live "
                f"({cmd.ttl_ms:g} ms): dropped (counted in {self.name}_expired_commands)"
            )
        self._metric(f"{self.name}_expired_commands", self.expired)
        return False

    def taken(self, cmd: StageCommand) -> None:
        """``cmd`` is the stage's new target: its TTL runs from now on; a hold ends."""
        self.expires_us = expiry_us(cmd)
        self.holding = False

    def runs_out(self, now_us: int) -> bool:
        """True once, at the first call at or after the last command's expiry: hold now."""
        if self.holding or self.expires_us is None or now_us < self.expires_us:
            return False
        self.holding = True
        self.holds += 1
        if self.holds == 1:
            self._warn(
                "no fresh command within the last one's time-to-live: holding "
                f"(counted in {self.name}_command_ttl_holds)"
            )
        return True

    def status(self, status: int) -> int:
        """``status`` with HOLD while the last command has run out."""
        return status | STATUS_HOLD if self.holding else status

    def report(self) -> None:
        """At the stop: the holds, only when there were any (a clean run's metrics stay)."""
        if self.holds:
            self._metric(f"{self.name}_command_ttl_holds", self.holds)
