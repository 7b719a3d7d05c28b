"""Message base class, the registry of message types, and the framework's own messages.

A message is a frozen, keyword-only dataclass deriving from :class:`Message`.
Every message carries ``t_us``: the graph time (integer microseconds) at which
its content is valid. Fields may be ``int``, ``float``, ``bool``, ``str``,
JSON-able lists and dicts, or ``numpy.ndarray`` (any dtype, structured ones
included); :mod:`ultrafine.runtime.wire` encodes them without pickle. A field is
declared with :func:`scalar` or :func:`array`, which give its meaning (and an array's
dtype and shape) to the published schemas (``ultrafine messages``, docs/messages.md);
its unit follows from its name's suffix (``_px``, ``_us``, ``_um``, ...).

Each message class has a language-neutral ``TYPE_NAME`` (default
``"<module short name>/<ClassName>"``) and an integer ``VERSION``: both travel
on the wire so that a reader can refuse a message it does not understand.
Domain messages (events, stars, estimates, stage commands) live with the blocks
that use them and derive from the same base.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

_REGISTRY: dict[str, type[Message]] = {}


def scalar(default: Any, doc: str, unit: str | None = None) -> Any:
    """A field holding one JSON value (number, bool, string, list, dict): its default and
    meaning; ``unit`` only where the name's suffix does not say it."""
    return dataclasses.field(default=default, metadata={"doc": doc, "unit": unit})


def array(dtype: Any, shape: str, doc: str, unit: str | None = None) -> Any:
    """A numpy array field (default None): the dtype it is sent with, its shape in symbols
    (``"(n,)"``, ``"(2, 2)"``) and its meaning."""
    meta = {"doc": doc, "unit": unit, "dtype": dtype, "shape": shape}
    return dataclasses.field(default=None, metadata=meta)


@dataclasses.dataclass(frozen=True, kw_only=True)
class Message:
    """Base of every message. ``t_us`` is graph time in microseconds."""

    TYPE_NAME: ClassVar[str] = "ultrafine/Message"
    VERSION: ClassVar[int] = 1

    t_us: int = scalar(0, "graph time at which the content is valid")

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "TYPE_NAME" not in cls.__dict__:
            cls.TYPE_NAME = f"ultrafine/{cls.__name__}"
        # Registration happens for the class as defined; the dataclass decorator
        # replaces nothing (it mutates the class in place), so this is stable.
        previous = _REGISTRY.get(cls.TYPE_NAME)
        if previous is not None and previous.__qualname__ != cls.__qualname__:
            raise TypeError(
                f"message type name {cls.TYPE_NAME!r} is used by both "
                f"{previous.__module__}.{previous.__qualname__} and "
                f"{cls.__module__}.{cls.__qualname__}"
            )
        _REGISTRY[cls.TYPE_NAME] = cls


_REGISTRY[Message.TYPE_NAME] = Message


def message_type(type_name: str) -> type[Message]:
    """Return the message class registered under ``type_name`` (KeyError if unknown)."""
    return _REGISTRY[type_name]


def known_message_types() -> dict[str, type[Message]]:
    """All message classes registered so far, by type name."""
    return dict(_REGISTRY)


def take_rows(msg: Message, keep: Any) -> Message:
    """A copy of ``msg`` with every numpy array field indexed by ``keep`` (a boolean mask or
    index array): the rows of a table-like message (an event frame, a star list)."""
    import numpy as np

    rows = {
        f.name: value[keep]
        for f in dataclasses.fields(msg)
        if isinstance(value := getattr(msg, f.name), np.ndarray)
    }
    return dataclasses.replace(msg, **rows)


def message(cls: type) -> type:
    """Decorator for message classes: a frozen, keyword-only dataclass."""
    return dataclasses.dataclass(frozen=True, kw_only=True)(cls)


# ---- messages the framework itself uses -------------------------------------------------


@message
class Scalar(Message):
    """One number sampled at ``t_us`` (test signals, controller outputs, metrics streams)."""

    value: float = scalar(0.0, "the sample", unit="")


@message
class Vector(Message):
    """A small float vector sampled at ``t_us`` (e.g. a 2-axis command)."""

    values: Any = array("<f8", "(n,)", "the samples", unit="")


@message
class Text(Message):
    """A line of text (logs, status)."""

    text: str = scalar("", "the line")


@message
class Blob(Message):
    """Raw bytes as a uint8 array: benchmarks and opaque payloads."""

    data: Any = array("|u1", "(n,)", "the bytes")
    sent_ns: int = scalar(0, "the sender's monotonic clock, for latency measurements")
