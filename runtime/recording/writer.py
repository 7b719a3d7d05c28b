"""MCAP recordings of output ports (docs/recording.md).

Each recorded port is an MCAP channel, topic ``block.port``, message encoding ``ufw1``:
every message's data is exactly its UFW1 wire encoding (docs/wire-format.md). Each message
type and version gets one schema (encoding ``ultrafine-ufw1``) whose data is JSON naming
the type, its version, its fields and where the format is documented. Messages are grouped
in zstd-compressed, indexed chunks (the ``mcap`` package's writer); a background thread
ends the open chunk every ``flush_s`` of wall time, so a killed process loses at most that
much. A clean close writes the summary section (schemas, channels, statistics, indexes).
"""

from __future__ import annotations

import dataclasses
import json
import threading
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from ultrafine.runtime.messages import Message, message_type
from ultrafine.runtime.recording import json_mirror
from ultrafine.runtime.wire import WireError, decode, decode_header, encode

MESSAGE_ENCODING = "ufw1"
SCHEMA_ENCODING = "ultrafine-ufw1"
PROFILE = ""  # no well-known MCAP profile fits: channels say their encoding
JSON_SUFFIX = "/json"  # topic of a port's JSON mirror (Foxglove plots)
CHUNK_SIZE = 4 * 1024 * 1024  # bytes; chunks are mostly ended by the flush timer first


def schema_data(cls: type[Message]) -> bytes:
    """The schema record's data for a message class: JSON a reader can use to decode it."""
    doc = {
        "type": cls.TYPE_NAME,
        "version": cls.VERSION,
        "wire_format": "UFW1, see docs/wire-format.md: magic, header length, JSON header, "
        "then each array field's raw bytes at its header offset",
        "fields": [{"name": f.name, "type": str(f.type)} for f in dataclasses.fields(cls)],
        "doc": (cls.__doc__ or "").strip(),
    }
    return json.dumps(doc, indent=1).encode()


class Recorder:
    """Writes messages of named topics to one MCAP file; thread-safe; flushes periodically.

    ``add_topic`` declares a channel (and its message type's schema, once); ``write`` encodes
    and appends a message at ``log_time_us`` (graph time when it was published);
    ``write_encoded`` appends an already encoded payload. ``close`` writes the summary.
    """

    def __init__(
        self,
        path: str | Path,
        flush_s: float = 1.0,
        metadata: dict | None = None,
        foxglove: bool = False,
    ):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library="ultrafine")
        if metadata:
            self._writer.add_metadata("ultrafine", {k: str(v) for k, v in metadata.items()})
        self._schemas: dict[tuple[str, int, bool], int] = {}
        self._channels: dict[tuple[str, str, int], int] = {}
        self._topics: dict[str, dict[str, str]] = {}
        self._sequence = 0
        self._lock = threading.Lock()
        self._dirty = False
        self._closed = threading.Event()
        self.flush_s = flush_s
        self.foxglove = foxglove  # also a JSON mirror of each message, on topic + "/json"
        self.messages = 0
        self.refused: dict[str, int] = {}  # topic -> messages of a type or version not its own
        self._flusher = threading.Thread(target=self._flush_loop, daemon=True, name="recorder")
        self._flusher.start()

    def add_topic(self, topic: str, metadata: dict[str, str] | None = None) -> None:
        """Declare ``topic`` and its channel metadata; its channel is written with its first
        message (one channel per message class seen on the topic)."""
        with self._lock:
            self._topics[topic] = dict(metadata or {})

    def _channel(self, topic: str, cls: type[Message], as_json: bool = False) -> int:
        key = (topic, cls.TYPE_NAME, cls.VERSION)
        if key not in self._channels:
            schema = (cls.TYPE_NAME, cls.VERSION, as_json)
            if schema not in self._schemas:
                self._schemas[schema] = self._writer.register_schema(
                    name=cls.TYPE_NAME,
                    encoding=json_mirror.SCHEMA_ENCODING if as_json else SCHEMA_ENCODING,
                    data=json_mirror.json_schema(cls) if as_json else schema_data(cls),
                )
            self._channels[key] = self._writer.register_channel(
                topic=topic,
                message_encoding=json_mirror.MESSAGE_ENCODING if as_json else MESSAGE_ENCODING,
                schema_id=self._schemas[schema],
                metadata={"version": str(cls.VERSION), **self._topics.get(topic, {})},
            )
        return self._channels[key]

    def write(self, topic: str, msg: Message, log_time_us: int) -> None:
        """Encode ``msg`` and append it to ``topic`` at graph time ``log_time_us``."""
        self._append(topic, type(msg), bytes(encode(msg)), log_time_us)
        if self.foxglove:
            mirror = json_mirror.mirror(msg)
            self._append(topic + JSON_SUFFIX, type(msg), mirror, log_time_us, as_json=True)

    def write_encoded(self, topic: str, payload: bytes, log_time_us: int | None) -> bool:
        """Append an encoded message (from the transport); its header names its type, and
        its ``t_us`` is the log time when ``log_time_us`` is None. A message of a type this
        process does not know, or of another version than its class (a foreign peer's), is
        refused and counted in ``refused``: its channel's schema could not describe it.
        Returns whether it was written."""
        header = decode_header(payload)
        cls = _known_class(header)
        if cls is None:
            with self._lock:
                self.refused[topic] = self.refused.get(topic, 0) + 1
            return False
        if log_time_us is None:
            fields = header["fields"] if isinstance(header["fields"], dict) else {}
            log_time_us = fields.get("t_us", 0)
            if isinstance(log_time_us, bool) or not isinstance(log_time_us, int):
                raise WireError(f"t_us must be an integer, got {log_time_us!r}")
        self._append(topic, cls, payload, log_time_us)
        if self.foxglove:
            mirror = json_mirror.mirror(decode(payload))
            self._append(topic + JSON_SUFFIX, cls, mirror, log_time_us, as_json=True)
        return True

    def _append(
        self, topic: str, cls: type[Message], payload: bytes, log_time_us: int, as_json=False
    ) -> None:
        t_ns = max(int(log_time_us), 0) * 1000  # MCAP times are unsigned nanoseconds
        with self._lock:
            if self._closed.is_set():
                return  # a late message after the end of the run
            self._sequence += 1
            channel = self._channel(topic, cls, as_json)
            self._writer.add_message(channel, t_ns, payload, t_ns, sequence=self._sequence)
            self._dirty = True
            self.messages += 1

    def flush(self) -> None:
        """End the open chunk and hand everything to the OS (survives a killed process)."""
        with self._lock:
            if self._dirty and not self._closed.is_set():
                self._writer.flush()
                self._dirty = False

    def _flush_loop(self) -> None:
        while not self._closed.wait(self.flush_s / 2):  # any message is on disk within flush_s
            self.flush()

    def close(self) -> None:
        """Write the last chunk and the summary section (indexes, statistics); idempotent."""
        with self._lock:
            if self._closed.is_set():
                return
            self._closed.set()
            if self.refused:  # in the file too: a reader sees what it does not hold
                counts = {topic: str(n) for topic, n in sorted(self.refused.items())}
                self._writer.add_metadata("ultrafine.refused", counts)
            self._writer.finish()
            self._file.close()
        self._flusher.join(timeout=1.0)


def _known_class(header: dict) -> type[Message] | None:
    """The class of an encoded message's header, if it is ours in the same version."""
    try:
        cls = message_type(header["type"])
    except (KeyError, TypeError):
        return None
    return cls if header["version"] == cls.VERSION else None


def open_recorder(graph: Any, out_dir: Path) -> Recorder:
    """A recorder for ``graph.record`` in the run folder ``out_dir``, its topics declared."""
    spec = graph.record
    path = Path(spec.path)
    recorder = Recorder(
        path if path.is_absolute() else Path(out_dir) / path,
        spec.flush_s,
        metadata={"graph": graph.name, "seed": graph.seed, "clock": graph.clock},
        foxglove=spec.foxglove,
    )
    for block, port in spec.ports:
        recorder.add_topic(f"{block}.{port}", {"block": block, "port": port, "graph": graph.name})
    return recorder


def attach_recorder(graph: Any, blocks: dict, clock: Any, out_dir: Path) -> Recorder:
    """Record ``graph.record``'s ports of the blocks of this process, stamped with graph time
    when each message is published (in-process: no transport, nothing lost)."""
    recorder = open_recorder(graph, out_dir)
    for block, port in graph.record.ports:
        topic = f"{block}.{port}"
        blocks[block]._outputs[port].connect(
            lambda msg, topic=topic: recorder.write(topic, msg, clock.now_us())
        )
    return recorder
