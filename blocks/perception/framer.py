"""Turning a batch of (filtered) events into its event frame."""

from __future__ import annotations

from ultrafine.blocks.messages.perception import EventBatch, EventFrame
from ultrafine.blocks.perception.frames import frame_of
from ultrafine.runtime.block import Block, Input, Output, on


class Framer(Block):
    """The event frame of each batch (after an event-domain filter, say)."""

    events = Input(EventBatch, doc="events of a window")
    frame = Output(EventFrame, doc="its event frame")

    @on(events)
    def build(self, b: EventBatch) -> None:
        self.frame.publish(frame_of(b.events, b.t_start_us, b.t_end_us, b.width, b.height, b.t_us))
