"""Blocks used only by the tests (importable as ``tests_blocks:Name`` in graphs)."""

from __future__ import annotations

import os
import signal
import time

from ultrafine.runtime.block import Block, Input, Output, every, on
from ultrafine.runtime.messages import Scalar, Text
from ultrafine.runtime.params import Param


class TextSource(Block):
    """Publishes a line of text per tick."""

    out = Output(Text)
    rate_hz = Param(10.0, gt=0)

    @every("rate_hz")
    def tick(self, t_us: int) -> None:
        self.out.publish(Text(t_us=t_us, text=f"t={t_us}"))


class Recorder(Block):
    """Keeps every message it gets (for in-process tests) and counts them as a metric."""

    inp = Input(Scalar)
    name_prefix = Param("rec")

    def start(self) -> None:
        self.seen: list[tuple[int, int, float]] = []

    @on(inp)
    def keep(self, msg: Scalar) -> None:
        self.seen.append((self.clock.now_us(), msg.t_us, msg.value))

    def stop(self) -> None:
        self.metric(f"{self.name_prefix}_count", len(self.seen))


class Burst(Block):
    """Publishes ``n`` messages per tick (to fill queues)."""

    out = Output(Scalar)
    rate_hz = Param(10.0, gt=0)
    n = Param(5)

    @every("rate_hz")
    def tick(self, t_us: int) -> None:
        for i in range(self.n):
            self.out.publish(Scalar(t_us=t_us, value=float(i)))


class Fail(Block):
    """Raises in its handler once graph time passes ``at_s``; or kills its own process."""

    inp = Input(Scalar)
    at_s = Param(0.5)
    how = Param("raise", choices=("raise", "sigkill", "hang"))

    @on(inp)
    def check(self, msg: Scalar) -> None:
        if msg.t_us < self.at_s * 1e6:
            return
        if self.how == "raise":
            raise ZeroDivisionError("injected failure")
        if self.how == "sigkill":
            os.kill(os.getpid(), signal.SIGKILL)
        time.sleep(0.5)  # "hang": longer than the handler deadline


class StopAt(Block):
    """Asks the graph to stop at ``at_s``."""

    inp = Input(Scalar)
    at_s = Param(0.5)

    @on(inp)
    def check(self, msg: Scalar) -> None:
        if msg.t_us >= self.at_s * 1e6:
            self.stop_graph()


class OpensAtStart(Block):
    """Opens ``path`` in start (a file that went away after the graph was checked, say)."""

    out = Output(Scalar)
    path = Param("missing.raw")

    def start(self) -> None:
        self._file = open(self.path, "rb")  # noqa: SIM115 - closed in stop

    def stop(self) -> None:
        self._file.close()
