"""Periodic test signal sources."""

from __future__ import annotations

import math

from ultrafine.runtime.block import Block, Output, every
from ultrafine.runtime.messages import Scalar
from ultrafine.runtime.params import Param


class SineSource(Block):
    """A sampled sine wave, optionally with white Gaussian noise from the block's seeded rng."""

    out = Output(Scalar, doc="offset + amplitude * sin(2 pi freq t) + noise")
    rate_hz = Param(100.0, doc="sample rate", unit="Hz", gt=0)
    freq_hz = Param(1.0, doc="sine frequency", unit="Hz", min=0)
    amplitude = Param(1.0, doc="peak amplitude")
    offset = Param(0.0, doc="constant added to every sample")
    noise_std = Param(0.0, doc="standard deviation of added white noise", min=0)

    @every("rate_hz")
    def sample(self, t_us: int) -> None:
        value = self.offset + self.amplitude * math.sin(2 * math.pi * self.freq_hz * t_us / 1e6)
        if self.noise_std:
            value += self.noise_std * float(self.rng.standard_normal())
        self.out.publish(Scalar(t_us=t_us, value=value))


class StepSource(Block):
    """A step from ``before`` to ``after`` at ``step_s``, sampled at ``rate_hz``."""

    out = Output(Scalar, doc="before until step_s, after from then on")
    rate_hz = Param(100.0, doc="sample rate", unit="Hz", gt=0)
    step_s = Param(0.0, doc="time of the step", unit="s", min=0)
    before = Param(0.0, doc="value before the step")
    after = Param(1.0, doc="value from the step on")

    @every("rate_hz")
    def sample(self, t_us: int) -> None:
        value = self.after if t_us >= self.step_s * 1e6 else self.before
        self.out.publish(Scalar(t_us=t_us, value=value))
