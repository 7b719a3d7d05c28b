"""A simulated piezo stage (the swap-in for hardware): commands in, actual position out."""

from __future__ import annotations

import math
from collections import deque

from ultrafine.blocks.messages.stage import CommandOrder, StageCommand, StageState
from ultrafine.blocks.stage.command_ttl import CommandTtl
from ultrafine.blocks.stage.limit_hold import LimitHold
from ultrafine.drivers.stage_models import (
    FlexureParams,
    FlexureStage,
    StepperParams,
    StepperStage,
)
from ultrafine.runtime.block import Block, Input, Output, every, on
from ultrafine.runtime.params import Param


class SimulatedStage(Block):
    """The paper's stepping piezo stage, or a flexure stage, moving the sensor package.

    A command takes effect ``latency_ms`` after it arrives (its target then moves on at the
    command's velocity); the stage moves as its model allows, and its actual position is
    published at ``rate_hz`` (the simulator reads it, so the image moves when the stage
    does). Non-finite targets are ignored, and so are commands older than the last one
    taken (a reordered link: ``CommandOrder``). An axis that sits at its travel limit for
    ``limit_hold_ms`` is held there (fault matrix row 4, ``LimitHold``): targets beyond the
    limit are no longer pushed, HOLD and RECENTRE are set in the status, a warning names
    the axis and ``<name>_limit_holds`` counts it; a target back inside releases it.
    A command that arrives after its time-to-live is dropped (``<name>_expired_commands``);
    when the last one taken runs out, the target stops where its ramp had got to and HOLD
    is set until a fresh command comes (fault row 13, ``CommandTtl``).
    """

    command = Input(StageCommand, doc="absolute targets", required=False)
    state = Output(StageState, doc="reported position (measured, or counted) and status")
    truth = Output(
        StageState,
        doc="the true position (the simulator's: for the camera when the stage has no encoder)",
    )
    model = Param("stepper", doc="which physics", choices=("stepper", "flexure"))
    rate_hz = Param(1000.0, doc="model update and publication rate", unit="Hz", gt=0)
    latency_ms = Param(1.0, doc="from command to the start of motion", unit="ms", min=0)
    travel_um = Param(
        500.0,
        doc="+- travel from the centre (the paper's trajectories span 414 um)",
        unit="um",
        gt=0,
    )
    step_nm = Param(50.0, doc="stepper: nominal step", unit="nm", gt=0)
    max_step_hz = Param(2000.0, doc="stepper: steps per second per axis", unit="Hz", gt=0)
    missed_step_prob = Param(0.002, doc="stepper: chance that a step does nothing", min=0, max=1)
    step_gain = Param(
        1.0, doc="stepper: true step over nominal (step-size drift, fault row 6)", min=0.1, max=2
    )
    encoder = Param(
        True, doc="stepper: measures its position (False: counts steps and reports the count)"
    )
    natural_hz = Param(400.0, doc="flexure: mechanical resonance", unit="Hz", gt=0)
    hysteresis_um = Param(0.02, doc="flexure: half-width of the hysteresis band", unit="um", min=0)
    limit_hold_ms = Param(500.0, doc="hold an axis this long at its travel limit", unit="ms", gt=0)

    def start(self) -> None:
        if self.model == "stepper":
            self.stage = StepperStage(
                StepperParams(
                    step_nm=self.step_nm,
                    max_step_hz=self.max_step_hz,
                    travel_um=self.travel_um,
                    missed_step_prob=self.missed_step_prob,
                    step_gain=self.step_gain,
                    encoder=self.encoder,
                ),
                self.rng,
            )
        else:
            self.stage = FlexureStage(
                FlexureParams(
                    travel_um=self.travel_um,
                    natural_hz=self.natural_hz,
                    hysteresis_um=self.hysteresis_um,
                ),
                self.rng,
            )
        self._pending: deque[tuple[int, float, float, float, float]] = deque()
        self._ramp: tuple[int, float, float, float, float] | None = None
        self._last_us = 0
        self.order = CommandOrder()
        self.ttl = CommandTtl(self.name, self.warn, self.metric)
        self.limits = LimitHold(self.name, self.limit_hold_ms, self.warn, self.metric)

    @on(command)
    def take(self, cmd: StageCommand) -> None:
        now_us = self.clock.now_us()
        if not self.ttl.arrived(cmd, now_us) or not self.order.take(cmd):
            return
        if math.isfinite(cmd.x_um) and math.isfinite(cmd.y_um):
            self.ttl.taken(cmd)
            due = now_us + int(round(self.latency_ms * 1000))
            v = (
                (cmd.vx_um_s, cmd.vy_um_s)
                if math.isfinite(cmd.vx_um_s + cmd.vy_um_s)
                else (0.0, 0.0)
            )
            self._pending.append((due, cmd.x_um, cmd.y_um, *v))

    @every("rate_hz")
    def step(self, t_us: int) -> None:
        self.stage.advance((t_us - self._last_us) / 1e6)  # up to now, on the old target
        self._last_us = t_us
        if self.ttl.runs_out(t_us):
            self._hold(self.ttl.expires_us)
        while self._pending and self._pending[0][0] <= t_us:
            self._ramp = self._pending.popleft()
        if self._ramp is not None:  # the target moves on at the commanded velocity
            due, x, y, vx, vy = self._ramp
            age_s = (t_us - due) / 1e6
            target = [x + vx * age_s, y + vy * age_s]
            here = [float(v) for v in self.stage.reported]  # a held axis is pushed no further
            limited = self.limits.limit(target, self.travel_um, here)
            # the target ramps on within the update period, on an axis the limit left alone
            v = [vx if limited[0] == target[0] else 0.0, vy if limited[1] == target[1] else 0.0]
            self.stage.set_target(*limited, *v)
        status = self.ttl.status(self.limits.watch(t_us, self.stage.status))
        vx, vy = (float(v) for v in self.stage.reported_velocity)
        x, y = self.stage.reported
        self.state.publish(StageState(t_us=t_us, x_um=float(x), y_um=float(y), status=status,
                                      vx_um_s=vx, vy_um_s=vy))  # fmt: skip
        if self.truth.connected:
            x, y = self.stage.pos
            self.truth.publish(StageState(t_us=t_us, x_um=float(x), y_um=float(y), status=status,
                                          vx_um_s=vx, vy_um_s=vy))  # fmt: skip

    def _hold(self, expired_us: int) -> None:
        """The last command ran out at ``expired_us``: what was due by then took effect,
        the rest is dropped, and the target stops where its ramp had got to."""
        while self._pending and self._pending[0][0] <= expired_us:
            self._ramp = self._pending.popleft()
        self._pending.clear()
        if self._ramp is not None:
            due, x, y, vx, vy = self._ramp
            age_s = max(expired_us - due, 0) / 1e6
            self._ramp = (due, x + vx * age_s, y + vy * age_s, 0.0, 0.0)

    @property
    def held(self) -> list[bool]:
        return self.limits.held

    @property
    def limit_holds(self) -> int:
        return self.limits.holds

    def stop(self) -> None:
        if self.order.dropped:  # only then: a clean run's metrics stay as they were
            self.metric(f"{self.name}_commands_out_of_order", self.order.dropped)
        self.ttl.report()
