"""Blocks for the fault-matrix tests (``fault_blocks:Name`` in graphs): a source of
filter states, a block that stalls its thread for a while (a GC pause, a slow handler:
a real-time run overruns), one that crashes its process once, one that hangs it (alive,
no progress) and a stage-state log."""

from __future__ import annotations

import os
import signal
import time

from ultrafine.blocks.messages.perception import FilterState
from ultrafine.blocks.messages.stage import StageState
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


class CrashOnce(Block):
    """Kills its own process (SIGKILL) at ``at_s`` the first time only: a flag file in
    the run folder says it already did, so the restarted process runs on."""

    inp = Input(FilterState)
    at_s = Param(1.0)
    how = Param("sigkill", choices=("sigkill", "raise"))

    @on(inp)
    def check(self, s: FilterState) -> None:
        flag = self.run_dir / f".crashed-{self.name}"
        if s.t_us < self.at_s * 1e6 or flag.exists():
            return
        flag.write_text(str(s.t_us))
        if self.how == "raise":
            raise RuntimeError("injected crash")
        os.kill(os.getpid(), signal.SIGKILL)


class StageLog(Block):
    """Writes every stage state it gets to ``stage.csv`` in the run folder
    (t_us,x_um,status)."""

    inp = Input(StageState)

    def start(self) -> None:
        self._f = open(self.run_dir / "stage.csv", "w", encoding="ascii")  # noqa: SIM115

    @on(inp)
    def take(self, s: StageState) -> None:
        self._f.write(f"{s.t_us},{s.x_um},{s.status}\n")

    def stop(self) -> None:
        self._f.close()


class CrashEvery(Block):
    """Raises in its handler from ``at_s`` on (graph time): every restarted process too."""

    inp = Input(FilterState)
    at_s = Param(1.0)

    @on(inp)
    def check(self, s: FilterState) -> None:
        if s.t_us >= self.at_s * 1e6:
            raise RuntimeError("injected crash")


class Hang(Block):
    """``hang_after_s`` after the first filter state its process's life got, its handler
    never returns (a deadlock, an endless wait: the process is alive and makes no
    progress): every life of the process hangs, each appending its graph time (us) to
    ``.hung-<name>`` in the run folder."""

    inp = Input(FilterState)
    hang_after_s = Param(1.0)

    def start(self) -> None:
        self._first_us: int | None = None

    @on(inp)
    def check(self, s: FilterState) -> None:
        if self._first_us is None:
            self._first_us = s.t_us
        if s.t_us - self._first_us < self.hang_after_s * 1e6:
            return
        with open(self.run_dir / f".hung-{self.name}", "a", encoding="ascii") as f:
            f.write(f"{s.t_us}\n")
        while True:
            time.sleep(1.0)
