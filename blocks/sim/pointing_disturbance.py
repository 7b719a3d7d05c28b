"""The platform's pointing disturbance as a block: drift samples ahead of time."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.harmonics import WheelSpeeds
from ultrafine.blocks.messages.pointing import DriftSamples
from ultrafine.blocks.sim.disturbance import KINDS, Sine, build_component, make_disturbance
from ultrafine.runtime.block import Block, Output, every
from ultrafine.runtime.params import Param, ParamError


class PointingDisturbance(Block):
    """Drift of the star field on the sensor: a paper trajectory, paper noise, and more.

    At each tick it publishes the samples of the coming window [t, t + 1/publish_hz), so a
    consumer simulating the window that just ended always has them.
    """

    drift = Output(DriftSamples, doc="drift samples (arcsec) of the next window, with truth")
    wheels = Output(
        WheelSpeeds,
        doc="the frequencies now of the sine components marked wheel: true, in their order "
        "(the ADCS's wheel tachometers)",
    )
    trajectory = Param(
        "none", doc="the paper's Table 3 trajectory", choices=("none", "linear", "square", "circle")
    )
    noise = Param(
        0.0,
        doc="paper noise level (1e-9 .. 1e-6): white jitter of "
        "84.4 * level / 1e-6 arcsec per axis at 100 Hz (NOTES.md)",
        min=0,
        max=1e-5,
    )
    jitter_arcsec = Param(0.0, doc="extra white jitter, per axis", unit="arcsec", min=0)
    jitter_rate_hz = Param(100.0, doc="rate at which the extra jitter is redrawn", unit="Hz", gt=0)
    components = Param(
        [],
        doc="extra components: [{kind: sine|step|random_walk|jitter|linear|square|circle, ...}]",
        type=list,
    )
    sample_hz = Param(1000.0, doc="samples per second of drift", unit="Hz", gt=0, max=1e6)
    publish_hz = Param(100.0, doc="messages per second (each covers 1/publish_hz)", unit="Hz", gt=0)

    @classmethod
    def check_params(cls, values: dict) -> None:
        rng = np.random.default_rng(0)
        for spec in values["components"]:
            if not isinstance(spec, dict):
                raise ParamError(
                    f"components: each must be a mapping with kind "
                    f"({', '.join(KINDS)}), got {spec!r}"
                )
            try:
                build_component(spec, rng)
            except ValueError as exc:
                raise ParamError(f"components: {exc}") from None
        if values["sample_hz"] < values["publish_hz"]:
            raise ParamError("sample_hz must be at least publish_hz")

    def start(self) -> None:
        self._model = make_disturbance(
            self.trajectory,
            self.noise,
            self.jitter_arcsec,
            self.jitter_rate_hz,
            self.components,
            self.rng,
        )
        self._next_sample = 0  # index of the next sample time, k / sample_hz
        self._wheels = [c for c in self._model.nominal if isinstance(c, Sine) and c.wheel]

    @every("publish_hz")
    def publish(self, t_us: int) -> None:
        if self._wheels and self.wheels.connected:
            speeds = np.array([w.freq_hz(t_us / 1e6) for w in self._wheels])
            self.wheels.publish(WheelSpeeds(t_us=t_us, freqs_hz=speeds))
        t_end_us = int(round(t_us + 1e6 / self.publish_hz))
        k_end = int(np.ceil(t_end_us * self.sample_hz / 1e6 - 1e-9))
        k = np.arange(self._next_sample, k_end)
        self._next_sample = k_end
        times_us = np.round(k * (1e6 / self.sample_hz)).astype(np.int64)
        # a sample 1 us before each jump holds the old value: interpolating between samples
        # then moves the image at the jump, not over the sample interval before it
        jumps = self._model.jumps_us(t_us, t_end_us)  # a jump at t_end needs t_end - 1 here
        if jumps.size:
            times_us = np.union1d(times_us, jumps - 1)
            times_us = times_us[(times_us >= t_us) & (times_us < t_end_us)]
        x, y, nx, ny = self._model.sample(times_us / 1e6)
        self.drift.publish(
            DriftSamples(
                t_us=t_us,
                t_start_us=t_us,
                t_end_us=t_end_us,
                times_us=times_us,
                x_arcsec=x,
                y_arcsec=y,
                nominal_x_arcsec=nx,
                nominal_y_arcsec=ny,
                jumps_us=jumps,
            )
        )
