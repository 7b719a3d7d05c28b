"""RecordingSource: one recorded port of an MCAP recording, replayed into a graph."""

from __future__ import annotations

from typing import Any

from ultrafine.runtime.block import Block, Output
from ultrafine.runtime.messages import Message, known_message_types, message_type
from ultrafine.runtime.params import Param, ParamError
from ultrafine.runtime.wire import WireError, decode


class RecordingSource(Block):
    """Replay the messages one port published in a recorded run (``ultrafine run --record``),
    each at the graph time it was published then, in the recorded order. In virtual time
    that is as fast as the CPU allows; in real time, paced as recorded. The output's message
    type is the recording's (or ``message_type``), checked against the graph's connections.
    """

    out = Output(Message, doc="the recorded messages, of the recorded type")
    path = Param(type=str, doc="MCAP recording (recording.mcap in a run folder)")
    port = Param(type=str, doc="recorded topic: the block.port that published it")
    message_type = Param("", doc="message type name (e.g. ultrafine/StarList); default: read it")
    stop_at_end = Param(False, doc="end the run after the last message (else other work goes on)")

    @classmethod
    def output_type(cls, params: dict[str, Any], port: str) -> type[Message]:
        """The class of the recorded messages (ParamError when the recording cannot tell)."""
        name = params.get("message_type") or ""
        if not name:
            # mcap loads only when a graph replays a recording, not for block listings
            from ultrafine.runtime.recording.read import RecordingError, topic_type

            try:
                found = topic_type(params["path"], params["port"])
            except RecordingError as exc:
                raise ParamError(str(exc)) from None
            if found is None:
                raise ParamError(f"{params['path']} has no topic {params['port']!r}")
            name = found[0]
        try:
            return message_type(name)
        except KeyError:
            known = ", ".join(sorted(known_message_types()))
            raise ParamError(f"unknown message type {name!r} (known: {known})") from None

    def start(self) -> None:
        from ultrafine.runtime.recording.read import read_messages

        self._type = self.output_type(self._params, "out")
        self._messages = read_messages(self.path, {self.port})
        self._next: Message | None = None
        self._next_us = 0
        self._advance(0)

    def _advance(self, now_us: int) -> None:
        """Decode the next recorded message and schedule it (never before ``now_us``)."""
        rec = next(self._messages, None)
        if rec is None:
            self._next = None
            if self.stop_at_end:  # once the work due now (the last message's) is done
                self._context.call_at(self.name, now_us, lambda _t: self.stop_graph())
            return
        try:
            msg = decode(rec.data)
        except WireError as exc:
            raise WireError(
                f"{self.path}: {self.port} at {rec.log_time_us} us: bad message ({exc})"
            ) from None
        if not isinstance(msg, self._type):
            raise WireError(
                f"{self.path}: {self.port} carries {type(msg).TYPE_NAME} at {rec.log_time_us} us, "
                f"expected {self._type.TYPE_NAME}"
            )
        self._next, self._next_us = msg, max(rec.log_time_us, now_us)
        self._context.call_at(self.name, self._next_us, self._emit)

    def _emit(self, t_us: int) -> None:
        msg = self._next
        self._advance(t_us)  # read ahead first: a damaged file fails before the message goes
        self.out.publish(msg)

    def stop(self) -> None:
        messages = getattr(self, "_messages", None)
        if messages is not None:
            messages.close()
