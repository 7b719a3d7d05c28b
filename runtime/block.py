"""Blocks: typed ports, parameters, handlers and timers declared on a class.

    class Gain(Block):
        '''Multiply a signal by a constant.'''
        inp = Input(Scalar, doc="signal in")
        out = Output(Scalar, doc="signal times k")
        k = Param(1.0, doc="gain")

        @on(inp)
        def scale(self, msg: Scalar) -> None:
            self.out.publish(Scalar(t_us=msg.t_us, value=self.k * msg.value))

A block never touches transport or wall time: the runtime hands it ``self.clock``
(graph time), ``self.rng`` (a numpy Generator seeded from the graph seed and the
block's name), ``self.metric(name, value)`` for evaluation results, and
``self.stop_graph()`` to end the run (a file source at its end, say).
Every input keeps its newest message in ``self.<input>.latest``, so an input
without a handler (or wired with ``hold: true``) is sampled, not reacted to.
"""

from __future__ import annotations

import dataclasses
import functools
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from ultrafine.runtime.messages import Message
from ultrafine.runtime.params import Param, ParamError


@dataclasses.dataclass
class Input:
    """An input port accepting messages of ``type`` (or a subclass)."""

    type: type[Message]
    doc: str = ""
    required: bool = True
    keep: int = 1  # how many of the newest messages ``history`` holds
    name: str = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, instance: Any, owner: type | None = None) -> Any:
        if instance is None:
            return self
        return instance._inputs[self.name]


@dataclasses.dataclass
class Output:
    """An output port publishing messages of ``type``."""

    type: type[Message]
    doc: str = ""
    name: str = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, instance: Any, owner: type | None = None) -> Any:
        if instance is None:
            return self
        return instance._outputs[self.name]


def on(port: Input) -> Callable[[Callable], Callable]:
    """Mark a method as the handler of ``port``: it is called with each message that arrives."""

    def mark(fn: Callable) -> Callable:
        fn._ultrafine_input = port  # its name is set only when the class body is complete
        return fn

    return mark


def every(rate_hz: float | str) -> Callable[[Callable], Callable]:
    """Mark a method as a periodic timer at ``rate_hz`` in graph time.

    ``rate_hz`` is a number or the name of a float parameter of the block (a parameter
    set to 0 turns the timer off). The method is
    called as ``method(t_us)`` with the tick's nominal graph time t = 0, 1/rate, 2/rate, ...
    (no drift: tick k is due at round(k * 1e6 / rate) us). In real time the call may come a
    little after its nominal time; ``self.clock.now_us()`` tells the actual time.
    """

    def mark(fn: Callable) -> Callable:
        fn._ultrafine_rate = rate_hz
        return fn

    return mark


class BoundInput:
    """An input port of a running block: the newest message, when it arrived, and (with
    ``Input(keep=N)``) the N newest messages in ``history``, oldest first."""

    __slots__ = ("name", "latest", "received_us", "count", "history")

    def __init__(self, name: str, keep: int = 1) -> None:
        self.name = name
        self.latest: Message | None = None
        self.received_us: int | None = None
        self.count = 0
        self.history: deque[Message] | None = deque(maxlen=keep) if keep > 1 else None

    def keep_at_least(self, n: int) -> None:
        """Let ``history`` hold at least the ``n`` newest messages (for a block whose
        parameters say how far back it looks, e.g. a window; call it in ``start``)."""
        if n > 1 and (self.history is None or (self.history.maxlen or 0) < n):
            self.history = deque(self.history or (), maxlen=n)

    def accept(self, msg: Message, now_us: int) -> None:
        """Record an arrival (called by the runtime before the handler, if any, runs)."""
        self.latest = msg
        self.received_us = now_us
        self.count += 1
        if self.history is not None:
            self.history.append(msg)


class BoundOutput:
    """An output port of a running block; ``publish`` hands a message to every edge."""

    __slots__ = ("name", "type", "_sinks", "count")

    def __init__(self, name: str, msg_type: type[Message]) -> None:
        self.name = name
        self.type = msg_type
        self._sinks: list[Callable[[Message], None]] = []
        self.count = 0

    def connect(self, sink: Callable[[Message], None]) -> None:
        self._sinks.append(sink)

    @property
    def connected(self) -> bool:
        """Whether anything receives this output (lets a block skip work nobody wants)."""
        return bool(self._sinks)

    def publish(self, msg: Message) -> None:
        if not isinstance(msg, self.type):
            raise TypeError(
                f"output {self.name!r} carries {self.type.__name__}, got {type(msg).__name__}"
            )
        self.count += 1
        for sink in self._sinks:
            sink(msg)


def _marks_started(start: Callable) -> Callable:
    @functools.wraps(start)
    def wrapped(self: Block) -> None:
        self._ultrafine_started = True  # first: a start that fails half way is stopped too
        start(self)

    wrapped._ultrafine_wrapped = True
    return wrapped


def _only_after_start(stop: Callable) -> Callable:
    @functools.wraps(stop)
    def wrapped(self: Block) -> None:
        if getattr(self, "_ultrafine_started", False):
            stop(self)

    wrapped._ultrafine_wrapped = True
    return wrapped


class Block:
    """Base class of all blocks. Subclasses declare Input, Output and Param class attributes.

    ``stop()`` runs only once ``start()`` has been called (even when start raised half way):
    a block that never started has nothing to flush or close, so its ``stop`` may rely on
    what its ``start`` set up, and a run whose first block fails to start gives one error,
    not one more from every other block's stop.
    """

    INPUTS: dict[str, Input] = {}
    OUTPUTS: dict[str, Output] = {}
    PARAMS: dict[str, Param] = {}
    HANDLERS: dict[str, str] = {}  # input name -> method name
    TIMERS: dict[str, float | str] = {}  # method name -> rate in Hz, or a param name
    #: True for a block that ends the run itself (a file source at the end of its file):
    #: a virtual-time graph with one needs no duration
    ENDS_RUN: bool = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        inputs, outputs, params, handlers, timers = {}, {}, {}, {}, {}
        for klass in reversed(cls.__mro__):
            for name, attr in vars(klass).items():
                if isinstance(attr, Input):
                    inputs[name] = attr
                elif isinstance(attr, Output):
                    outputs[name] = attr
                elif isinstance(attr, Param):
                    params[name] = attr
                elif callable(attr) and hasattr(attr, "_ultrafine_input"):
                    port = attr._ultrafine_input
                    handlers[port.name if isinstance(port, Input) else port] = name
                elif callable(attr) and hasattr(attr, "_ultrafine_rate"):
                    timers[name] = attr._ultrafine_rate
        for port in handlers:
            if port not in inputs:
                raise TypeError(f"{cls.__name__}: handler for unknown input {port!r}")
        for method, rate in timers.items():
            if isinstance(rate, str) and rate not in params:
                raise TypeError(f"{cls.__name__}.{method}: timer rate names no parameter {rate!r}")
        cls.INPUTS, cls.OUTPUTS, cls.PARAMS = inputs, outputs, params
        cls.HANDLERS, cls.TIMERS = handlers, timers
        own = vars(cls)
        for hook, wrap in (("start", _marks_started), ("stop", _only_after_start)):
            if hook in own and not getattr(own[hook], "_ultrafine_wrapped", False):
                setattr(cls, hook, wrap(own[hook]))

    def __init__(self, name: str, params: dict[str, Any] | None = None, *, context: Any = None):
        self.name = name
        self._params = self.resolve_params(params or {})
        self._inputs = {n: BoundInput(n, p.keep) for n, p in self.INPUTS.items()}
        self._outputs = {n: BoundOutput(n, p.type) for n, p in self.OUTPUTS.items()}
        self._context = context
        self.clock = context.clock if context is not None else None
        self.rng = context.rng_for(name) if context is not None else np.random.default_rng(0)

    @classmethod
    def resolve_params(cls, given: dict[str, Any]) -> dict[str, Any]:
        """Check ``given`` against the schema; return every parameter's value (ParamError)."""
        unknown = sorted(set(given) - set(cls.PARAMS))
        if unknown:
            raise ParamError(f"unknown parameters {unknown}")
        values: dict[str, Any] = {}
        for name, spec in cls.PARAMS.items():
            if name in given:
                values[name] = spec.coerce(given[name])
            elif spec.required:
                raise ParamError(f"parameter {name!r} is required")
            else:
                values[name] = spec.default
        cls.check_params(values)
        return values

    @classmethod
    def check_params(cls, values: dict[str, Any]) -> None:
        """Override to check relations between parameters; raise ParamError."""

    # ---- hooks -----------------------------------------------------------------------
    def start(self) -> None:
        """Called once before the first message or timer, at graph time 0."""
        self._ultrafine_started = True

    def stop(self) -> None:
        """Called once when the graph stops, if ``start`` was called: flush and close what
        the block opened."""

    # ---- services from the runtime ---------------------------------------------------
    def metric(self, name: str, value: float) -> None:
        """Publish an evaluation result into the run's metrics.json."""
        self._context.metric(name, value)

    def warn(self, message: str) -> None:
        """Report a problem that does not stop the run (shown, and kept in run.json)."""
        self._context.warn(f"block {self.name!r}: {message}")

    def runtime_stats(self) -> dict[str, Any] | None:
        """A read-only summary of this process's runtime: per-block handler time, cycle
        slips and the latency of edges from other hosts (runtime/execution/runtime_view.py), built
        when asked. None where no engine runs the block (BlockHarness)."""
        view = getattr(self._context, "runtime_stats", None)
        return view() if view is not None else None

    def stop_graph(self) -> None:
        """Ask the runtime to end the run after the current handler."""
        self._context.request_stop(f"block {self.name!r} asked to stop")

    def timer_rate_hz(self, method: str) -> float:
        rate = self.TIMERS[method]
        return float(self._params[rate]) if isinstance(rate, str) else float(rate)

    def running_timers(self) -> list[str]:
        """The timers that run, in declaration order: a rate of 0 turns a timer off."""
        return [m for m in self.TIMERS if self.timer_rate_hz(m) > 0]

    @property
    def run_dir(self) -> Any:
        """The run's output folder (a pathlib.Path), for blocks that write files."""
        return self._context.out_dir
