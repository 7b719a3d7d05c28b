"""Perception v2 as the replay graph runs it (batcher -> EventStarTracker), for benchmarks.

Each block sits in a :class:`~ultrafine.runtime.execution.harness.BlockHarness` that captures only
the ports ``graphs/replay-open-loop.yaml`` wires, so the blocks do the work they do in the
graph and no more (the batcher builds no frames).
"""

from __future__ import annotations

from ultrafine.blocks.messages.events import EventPacket
from ultrafine.blocks.perception.batcher import Batcher
from ultrafine.blocks.perception.event_star_tracker import EventStarTracker
from ultrafine.runtime.execution.harness import BlockHarness


class ReplayChain:
    """The replay graph's perception: ``window(packet)`` gives its newest estimate."""

    def __init__(self, window_ms: float = 10.0, tracker_params: dict | None = None,
                 seed: int = 1, window_hz: float = 0.0) -> None:  # fmt: skip
        """``window_hz`` > 0: windows of ``window_ms`` that many times a second (sliding)."""
        batcher = {"window_ms": window_ms, "window_hz": window_hz}
        self.batcher = BlockHarness(Batcher, batcher, name="batcher", seed=seed,
                                    outputs=("events",))  # fmt: skip
        self.tracker = BlockHarness(EventStarTracker, tracker_params or {}, name="tracker",
                                    seed=seed, outputs=("state",))  # fmt: skip

    def window(self, packet: EventPacket) -> tuple[int, float, float, bool]:
        """One packet through the batcher and the tracker: the newest estimate (t_us, x_px,
        y_px, valid); ``(packet.t_us, 0, 0, False)`` if the packet closed no window."""
        batches = self.batcher.outputs["events"]
        self.batcher.feed("packets", packet)
        for batch in batches:
            self.tracker.feed("events", batch, packet.t_us)
        batches.clear()
        states = self.tracker.outputs["state"]
        if not states:
            return packet.t_us, 0.0, 0.0, False
        s = states[-1]
        states.clear()
        return s.t_us, s.x_px, s.y_px, bool(s.valid)

    def stop(self) -> dict[str, float]:
        """Stop both blocks; their metrics."""
        for h in (self.batcher, self.tracker):
            h.block.stop()
        return {**self.batcher.metrics, **self.tracker.metrics}
