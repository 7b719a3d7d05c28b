"""Blocks for the fault-matrix tests (``fault_blocks:Name`` in graphs): a source of
filter states and a block that stalls its thread for a while (a GC pause, a slow
handler), so a real-time run overruns."""

from __future__ import annotations

import time

from ultrafine.blocks.messages.perception import FilterState
from ultrafine.runtime.block import Block, Input, Output, every, on
from ultrafine.runtime.params import Param


class Estimates(Block):
    """A valid filter state every tick, 2 px off the setpoint, stamped now."""

    out = Output(FilterState)
    rate_hz = Param(20.0, gt=0)

    @every("rate_hz")
    def tick(self, t_us: int) -> None:
        self.out.publish(FilterState(t_us=t_us, valid=True, x_px=2.0, y_px=0.0, state="tracking"))


class Stall(Block):
    """Passes filter states on; from ``at_s`` to ``until_s`` each one first sleeps
    ``pause_ms`` of wall time (it keeps its old time stamp: it arrives late)."""

    inp = Input(FilterState)
    out = Output(FilterState)
    at_s = Param(0.5)
    until_s = Param(1.0)
    pause_ms = Param(300.0)

    @on(inp)
    def take(self, s: FilterState) -> None:
        if self.at_s * 1e6 <= s.t_us < self.until_s * 1e6:
            time.sleep(self.pause_ms / 1000)
        self.out.publish(s)
