"""Stateless arithmetic on scalar signals."""

from __future__ import annotations

from ultrafine.runtime.block import Block, Input, Output, on
from ultrafine.runtime.messages import Scalar
from ultrafine.runtime.params import Param


class Gain(Block):
    """Multiply a signal by a constant: out = k * inp."""

    inp = Input(Scalar, doc="signal in")
    out = Output(Scalar, doc="k times the input, same timestamp")
    k = Param(1.0, doc="gain")

    @on(inp)
    def scale(self, msg: Scalar) -> None:
        self.out.publish(Scalar(t_us=msg.t_us, value=self.k * msg.value))


class Difference(Block):
    """out = reference - measurement, computed on each measurement (the reference is sampled)."""

    reference = Input(Scalar, doc="the wanted value (its newest sample is used)")
    measurement = Input(Scalar, doc="the measured value; each one triggers an output")
    out = Output(Scalar, doc="reference minus measurement")

    @on(measurement)
    def compare(self, msg: Scalar) -> None:
        ref = self.reference.latest
        reference = ref.value if ref is not None else 0.0
        self.out.publish(Scalar(t_us=msg.t_us, value=reference - msg.value))
