"""The stage over CANopen: the hardware twin of SimulatedStage (same ports).

The block only translates messages; the bus, the CiA 402 drive and all safety (clamps,
NaN rejection, command deadline, heartbeat) live in ``ultrafine.drivers``. With
``simulate_drive: true`` it starts the simulated drive on the same (virtual) bus in this
process, so a graph runs the whole CAN path without hardware.
"""

from __future__ import annotations

from ultrafine.blocks.messages.stage import CommandOrder, StageCommand, StageState
from ultrafine.blocks.stage.command_ttl import CommandTtl
from ultrafine.blocks.stage.limit_hold import LimitHold
from ultrafine.drivers.canopen_stage import (
    CanopenStage,
    StageBusConfig,
    StageBusError,
    check_interface,
)
from ultrafine.drivers.sim_drive import SimDrive
from ultrafine.drivers.stage_models import (
    STATUS_FAULT,
    STATUS_HOLD,
    STATUS_LIMIT_X,
    STATUS_LIMIT_Y,
    STATUS_MOVING,
)
from ultrafine.runtime.block import Block, Input, Output, every, on
from ultrafine.runtime.params import Param, ParamError


class CanStage(Block):
    """A two-axis piezo stage drive on a CAN bus (CiA 402 over CANopen).

    Commands are absolute targets; the actual position from the drive's TPDOs is
    published at ``rate_hz``. Status bits as SimulatedStage's; FAULT while the drive is
    lost or not enabled, HOLD while no fresh command has arrived within the deadline.
    Commands older than the last one taken are dropped (``CommandOrder``). A drive fault
    is reset at most ``max_fault_resets`` times, then latched until the operator calls
    ``acknowledge_fault()``; metrics ``<name>_drive_faults``, ``_fault_resets`` and
    ``_fault_latched`` follow it. After a drive reboot the position is unknown: FAULT and
    HOLD, commands refused, ``<name>_unreferenced`` 1, until ``rereference()`` (row 9).
    An axis at its travel limit for ``limit_hold_ms`` is held there with a re-centre
    request, as in SimulatedStage (``LimitHold``, row 4). A command past its time-to-live
    is dropped on arrival; when the last one taken runs out, the set-point is held where
    it is and HOLD set until a fresh command (``CommandTtl``, row 13; the driver's own
    ``command_deadline_ms`` holds too, in wall time).
    """

    command = Input(StageCommand, doc="absolute targets", required=False)
    state = Output(StageState, doc="actual position and status")
    rate_hz = Param(100.0, doc="publication rate of the state", unit="Hz", gt=0)
    interface = Param("virtual", doc="python-can interface (socketcan on a Jetson)")
    channel = Param("ultrafine-stage", doc="bus channel (can0 on a Jetson)")
    node_id = Param(5, doc="CANopen node id of the drive", min=1, max=127)
    master_id = Param(1, doc="CANopen node id of our heartbeat (the master)", min=1, max=127)
    bitrate = Param(0, doc="bus bit rate (0: the interface's own; socketcan: ip link's)", min=0)
    mode = Param(
        "stepper", doc="stepper: Profile Position, flexure: CSP", choices=("stepper", "flexure")
    )
    travel_um = Param(50.0, doc="+- travel the driver allows", unit="um", gt=0)
    max_speed_um_s = Param(500.0, doc="set-point rate limit per axis", unit="um/s", gt=0)
    command_deadline_ms = Param(200.0, doc="hold when no command this long", unit="ms", gt=0)
    heartbeat_ms = Param(50, doc="heartbeat period both ways", unit="ms", min=10, max=1000)
    heartbeat_lost_ms = Param(
        150, doc="silence after which a side is lost", unit="ms", min=20, max=65535
    )
    max_fault_resets = Param(3, doc="drive fault resets before latching", min=0, max=10)
    simulate_drive = Param(False, doc="start a simulated drive on the same bus (CI)")
    limit_hold_ms = Param(500.0, doc="hold an axis this long at its travel limit", unit="ms", gt=0)

    @classmethod
    def check_params(cls, values: dict) -> None:
        if values["simulate_drive"] and values["interface"] != "virtual":
            raise ParamError("simulate_drive needs interface: virtual")
        try:
            check_interface(values["interface"])
        except ValueError as exc:
            raise ParamError(f"interface: {exc}") from None
        if values["master_id"] == values["node_id"]:
            raise ParamError(f"master_id and node_id are both {values['node_id']}: two nodes")
        if values["heartbeat_lost_ms"] <= values["heartbeat_ms"]:
            raise ParamError("heartbeat_lost_ms must be longer than heartbeat_ms")

    def start(self) -> None:
        self.order = CommandOrder()
        self.ttl = CommandTtl(self.name, self.warn, self.metric)
        self._fault_report = (0, 0, False)
        self.limits = LimitHold(self.name, self.limit_hold_ms, self.warn, self.metric)
        self._referenced = True
        self._sim = None
        if self.simulate_drive:
            self._sim = SimDrive(
                self.channel,
                node_id=self.node_id,
                model=self.mode,
                travel_um=self.travel_um,
                seed=int(self.rng.integers(2**31)),
            ).start()
        self.driver = CanopenStage(
            StageBusConfig(
                interface=self.interface,
                channel=self.channel,
                node_id=self.node_id,
                master_id=self.master_id,
                bitrate=self.bitrate or None,
                mode=self.mode,
                travel_um=self.travel_um,
                max_speed_um_s=self.max_speed_um_s,
                command_deadline_ms=self.command_deadline_ms,
                heartbeat_ms=self.heartbeat_ms,
                heartbeat_lost_ms=self.heartbeat_lost_ms,
                max_fault_resets=self.max_fault_resets,
            ),
            on_warning=self.warn,
        )
        try:
            self.driver.open()
        except StageBusError:
            if self._sim is not None:
                self._sim.stop()
            raise  # its message names the interface and channel; no CAN traceback below

    @on(command)
    def take(self, cmd: StageCommand) -> None:
        if not self.ttl.arrived(cmd, self.clock.now_us()):
            return
        if not self.order.take(cmd):
            self.metric("stage_commands_out_of_order", self.order.dropped)
            return
        s = self.driver.snapshot()  # a held axis is pushed beyond its limit no further
        here = [s.setpoint_x_um, s.setpoint_y_um]
        x, y = self.limits.limit([cmd.x_um, cmd.y_um], self.travel_um, here)
        if self.driver.command(x, y):
            self.ttl.taken(cmd)
        elif self.driver.referenced:
            self.metric("stage_rejected_nonfinite", self.driver.guard.rejected_nonfinite)

    @every("rate_hz")
    def publish(self, t_us: int) -> None:
        s = self.driver.snapshot()
        if self.ttl.runs_out(t_us) and s.referenced:  # no fresh command: stop where it is
            self.driver.command(s.setpoint_x_um, s.setpoint_y_um)
        status = 0
        if abs(s.x_um - s.setpoint_x_um) > 0.1 or abs(s.y_um - s.setpoint_y_um) > 0.1:
            status |= STATUS_MOVING
        status |= STATUS_LIMIT_X if s.at_limit[0] else 0
        status |= STATUS_LIMIT_Y if s.at_limit[1] else 0
        status |= STATUS_HOLD if s.holding else 0
        if not s.online or s.states != ("OPERATION ENABLED",) * 2 or not s.referenced:
            status |= STATUS_FAULT  # not referenced: position unknown after a reboot
        if not s.referenced:
            status |= STATUS_HOLD
        status = self.ttl.status(self.limits.watch(t_us, status))
        if s.referenced != self._referenced:
            self._referenced = s.referenced
            self.metric(f"{self.name}_unreferenced", float(not s.referenced))
        self.state.publish(StageState(t_us=t_us, x_um=s.x_um, y_um=s.y_um, status=status))
        f = self.driver.faults
        report = (f.faults, f.resets, f.latched)
        if report != self._fault_report:  # metrics on change only
            self._fault_report = report
            self.metric(f"{self.name}_drive_faults", f.faults)
            self.metric(f"{self.name}_fault_resets", f.resets)
            self.metric(f"{self.name}_fault_latched", float(f.latched))

    def acknowledge_fault(self) -> bool:
        """The operator's go-ahead after a latched drive fault (see the driver's)."""
        return self.driver.acknowledge_fault()

    def rereference(self) -> bool:
        """After a drive reboot: the position is known again (see the driver's)."""
        return self.driver.rereference()

    def stop(self) -> None:
        self.ttl.report()
        self.driver.close()
        if self._sim is not None:
            self._sim.stop()
