"""A first-order plant, sampled on its own timer: the simplest thing to close a loop around."""

from __future__ import annotations

from ultrafine.runtime.block import Block, Input, Output, every
from ultrafine.runtime.messages import Scalar
from ultrafine.runtime.params import Param


class FirstOrderPlant(Block):
    """dy/dt = (gain * u - y) / tau, integrated exactly over each step with u held."""

    u = Input(Scalar, doc="input, sampled (zero-order hold) at each step")
    y = Output(Scalar, doc="plant output")
    rate_hz = Param(1000.0, doc="integration and output rate", unit="Hz", gt=0)
    tau_s = Param(0.05, doc="time constant", unit="s", gt=0)
    gain = Param(1.0, doc="static gain")
    y0 = Param(0.0, doc="initial output")

    def start(self) -> None:
        import math

        self._y = self.y0
        self._decay = math.exp(-1.0 / (self.rate_hz * self.tau_s))

    @every("rate_hz")
    def step(self, t_us: int) -> None:
        self.y.publish(Scalar(t_us=t_us, value=self._y))
        u = self.u.latest.value if self.u.latest is not None else 0.0
        target = self.gain * u
        self._y = target + (self._y - target) * self._decay
