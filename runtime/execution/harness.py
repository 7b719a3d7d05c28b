"""Run one block alone: feed it messages, fire its timers, read what it published.

    h = BlockHarness(Gain, {"k": 2.0})
    h.feed("inp", Scalar(t_us=10, value=1.5))
    assert h.outputs["out"][-1].value == 3.0

Graph time is virtual and set by the test (``at_us=``); the block gets the same services
as in a graph (clock, seeded rng, metrics, run folder). Exceptions from the block propagate
to the test unchanged.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from ultrafine.runtime.block import Block
from ultrafine.runtime.execution.scheduler import VirtualClock
from ultrafine.runtime.execution.seeding import block_rng
from ultrafine.runtime.messages import Message


class _HarnessContext:
    def __init__(self, seed: int, out_dir: Path) -> None:
        self.clock = VirtualClock()
        self.out_dir = out_dir
        self.seed = seed
        self.metrics: dict[str, float] = {}
        self.stop_requested: str | None = None
        self.warnings: list[str] = []

    def rng_for(self, name: str):
        return block_rng(self.seed, name)

    def metric(self, name: str, value: float) -> None:
        self.metrics[name] = float(value)

    def request_stop(self, reason: str) -> None:
        self.stop_requested = reason

    def warn(self, message: str) -> None:
        self.warnings.append(message)


class BlockHarness:
    """One block instance with its outputs captured in lists (``outputs[port]``)."""

    def __init__(
        self,
        cls: type[Block],
        params: dict[str, Any] | None = None,
        *,
        name: str = "block",
        seed: int = 0,
        out_dir: Path | None = None,
        start: bool = True,
        outputs: tuple[str, ...] | None = None,
    ) -> None:
        """``outputs``: the ports to capture (default all); the others stay unconnected, as
        in a graph that does not wire them (blocks skip work for unconnected outputs)."""
        if out_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="ultrafine-harness-")
            out_dir = Path(self._tmp.name)
        self.context = _HarnessContext(seed, Path(out_dir))
        self.block = cls(name, params or {}, context=self.context)
        unknown = set(outputs or ()) - set(cls.OUTPUTS)
        if unknown:
            raise KeyError(f"{cls.__name__} has no outputs {sorted(unknown)}")
        self.outputs: dict[str, list[Message]] = {port: [] for port in cls.OUTPUTS}
        for port, bound in self.block._outputs.items():
            if outputs is None or port in outputs:
                bound.connect(self.outputs[port].append)
        self.started = False
        if start:
            self.start()

    @property
    def metrics(self) -> dict[str, float]:
        return self.context.metrics

    @property
    def now_us(self) -> int:
        return self.context.clock.now_us()

    def _at(self, at_us: int | None) -> None:
        if at_us is not None:
            if at_us < self.now_us:
                raise ValueError(f"graph time cannot go back from {self.now_us} to {at_us} us")
            self.context.clock._now_us = int(at_us)

    def start(self) -> None:
        self.block.start()
        self.started = True

    def feed(self, port: str, msg: Message, at_us: int | None = None) -> None:
        """Deliver ``msg`` to input ``port`` at graph time ``at_us`` (default: ``msg.t_us``)."""
        if port not in self.block.INPUTS:
            raise KeyError(f"{type(self.block).__name__} has no input {port!r}")
        self._at(msg.t_us if at_us is None else at_us)
        self.block._inputs[port].accept(msg, self.now_us)
        method = self.block.HANDLERS.get(port)
        if method is not None:
            getattr(self.block, method)(msg)

    def tick(self, method: str | None = None, at_us: int | None = None) -> None:
        """Fire timer ``method`` (the block's only timer if omitted) at ``at_us``."""
        timers = list(self.block.TIMERS)
        if method is None:
            if len(timers) != 1:
                raise ValueError(f"name the timer: {timers}")
            method = timers[0]
        self._at(at_us)
        getattr(self.block, method)(self.now_us)

    def run_timers(self, until_us: int) -> None:
        """Fire every timer at its nominal ticks from now until ``until_us`` (exclusive)."""
        due: list[tuple[int, int, str]] = []
        for order, method in enumerate(self.block.running_timers()):
            period = 1e6 / self.block.timer_rate_hz(method)
            k = int(-(-self.now_us // period))  # first tick at or after now
            while round(k * period) < until_us:
                due.append((round(k * period), order, method))
                k += 1
        for t_us, _, method in sorted(due):
            self.tick(method, t_us)
        self._at(until_us)

    def stop(self) -> None:
        self.block.stop()
