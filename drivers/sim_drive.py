"""A simulated two-axis CiA 402 stage drive: a real CANopen slave on a python-can bus.

The drive is a ``canopen.LocalNode`` built from the shipped EDS; it answers SDO and NMT,
produces its heartbeat (0x1017), consumes the master's (0x1016), receives RPDOs and sends
TPDOs as the master mapped them by SDO, and moves a ``drivers.stage_models`` stage in its
own thread. Tests tell it to stop heartbeating, drop off the bus, rejoin, reboot, stop
answering SDO, or fault (the FAULT state and an EMCY message).
"""

from __future__ import annotations

import threading
import time
from typing import Any

import canopen
import numpy as np

from ultrafine.drivers.stage_models import FlexureParams, FlexureStage, StepperParams, StepperStage

from . import cia402 as c
from .cycles import next_due
from .sim_axis import SimAxis

_LIVE = {
    c.STATUSWORD,
    c.MODES_DISPLAY,
    c.POSITION_ACTUAL_NM,
    c.CONTROLWORD,
    c.TARGET_POSITION_NM,
    c.MODES_OF_OPERATION,
    c.PROFILE_VELOCITY_NM_S,
}


class SimDrive:
    """The swap-in for the real drive: same object dictionary, same bus traffic."""

    def __init__(
        self,
        channel: str,
        *,
        interface: str = "virtual",
        node_id: int = 5,
        model: str = "flexure",
        travel_um: float = 50.0,
        physics_hz: float = 500.0,
        seed: int = 0,
    ) -> None:
        self.channel, self.interface, self.node_id = channel, interface, node_id
        self.model_name, self.travel_um, self.physics_hz = model, travel_um, physics_hz
        self.rng = np.random.default_rng(seed)
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.network: canopen.Network | None = None
        self.master_quick_stops = 0  # fault reactions to a lost master heartbeat
        self._sdo_muted = False
        self._power_up(np.zeros(2))

    # ---- life cycle ---------------------------------------------------------------------
    def start(self) -> SimDrive:
        self._join_bus()
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="sim-drive", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._leave_bus()

    def set_heartbeat(self, on: bool) -> None:
        """Stop (False) or resume (True) the heartbeat while staying on the bus."""
        with self._lock:
            if on:
                self.node.nmt.start_heartbeat(self.node.sdo[c.HEARTBEAT_PRODUCER_MS].raw)
            else:
                self.node.nmt.stop_heartbeat()

    def drop_off_bus(self) -> None:
        """Go silent (a cut cable): no heartbeat, no PDO, no SDO answers; state is kept."""
        self._leave_bus()

    def rejoin_bus(self) -> None:
        """Come back after ``drop_off_bus`` with the same state and position."""
        with self._lock:
            self._join_bus()

    def mute_sdo(self, mute: bool = True) -> None:
        """Stop (True) or resume answering SDO requests while heartbeating: every SDO
        transfer of the master times out (a drive whose firmware is hung, row 7)."""
        with self._lock:
            if self.network is None or mute == self._sdo_muted:
                return
            self._sdo_muted = mute
            if mute:
                self.network.unsubscribe(self.node.sdo.rx_cobid, self.node.sdo.on_request)
            else:
                self.network.subscribe(self.node.sdo.rx_cobid, self.node.sdo.on_request)

    def reboot(self, position_um: tuple[float, float] | None = None) -> None:
        """Power-cycle: factory object dictionary, SWITCH ON DISABLED, boot-up message, and
        the stage somewhere the master cannot know (``position_um`` or a random place)."""
        if position_um is None:
            position_um = self.rng.uniform(-0.3, 0.3, 2) * self.travel_um
        self._leave_bus()
        with self._lock:
            self._power_up(np.asarray(position_um, dtype=float))
            self._join_bus()

    def inject_fault(self, code: int = 0x2310, resets_to_clear: int | None = 1) -> None:
        """A drive fault on both axes (default: over-current, EMCY 0x2310): FAULT state,
        motion stopped, an EMCY message on the bus. The ``resets_to_clear``-th fault reset
        clears it; None makes it persistent (no reset clears it)."""
        with self._lock:
            for i, axis in enumerate(self.axes):
                axis.fault(float(self.stage.pos[i]), resets_to_clear)
            if self.network is not None:
                self.node.emcy.send(code, register=0x03)  # generic + current

    def clear_fault(self) -> None:
        """The cause is gone (an operator fixed it): the next fault reset clears it."""
        with self._lock:
            for axis in self.axes:
                axis.resets_to_clear = axis.fault_resets + 1

    # ---- what tests look at -------------------------------------------------------------
    @property
    def position_um(self) -> tuple[float, float]:
        with self._lock:
            return float(self.stage.pos[0]), float(self.stage.pos[1])

    @property
    def states(self) -> tuple[str, str]:
        with self._lock:
            return self.axes[0].state, self.axes[1].state

    @property
    def nmt_state(self) -> str:
        return self.node.nmt.state

    # ---- internals ----------------------------------------------------------------------
    def _power_up(self, position_um: np.ndarray) -> None:
        if self.model_name == "stepper":
            self.stage = StepperStage(StepperParams(travel_um=self.travel_um), self.rng)
        else:
            self.stage = FlexureStage(FlexureParams(travel_um=self.travel_um), self.rng)
        self.stage.pos = position_um.copy()
        self.stage.target = position_um.copy()
        if hasattr(self.stage, "_played"):
            self.stage._played = position_um.copy()  # the flexure starts at rest there
        lim = c.um_to_nm(self.travel_um)
        self.axes = [SimAxis(-lim, lim), SimAxis(-lim, lim)]
        for i, axis in enumerate(self.axes):
            axis.setpoint_um = axis.goal_um = float(position_um[i])
        self.node = canopen.LocalNode(self.node_id, c.eds_path())
        self.node.add_read_callback(self._on_read)
        self.node.add_write_callback(self._on_write)
        self._master_hb: tuple[int, float] | None = None  # (node id, timeout s)
        self._master_seen_s = time.monotonic()
        self._pdo_live = False
        self._next_tpdo_s = 0.0

    def _join_bus(self) -> None:
        if self.network is not None:
            return
        self.network = canopen.Network()
        self.network.NOTIFIER_CYCLE = 0.05  # receive poll: bounds how long leaving takes
        self.network.connect(interface=self.interface, channel=self.channel)
        self.network.add_node(self.node)
        self.network.subscribe(0, self._on_nmt)
        if self._master_hb is not None:
            self.network.subscribe(0x700 + self._master_hb[0], self._on_master_heartbeat)
        self._master_seen_s = time.monotonic()
        if self.node.nmt.state == "INITIALISING":
            self.node.nmt.send_command(0x81)  # boot-up message
            self.node.nmt.send_command(0x80)  # to PRE-OPERATIONAL: heartbeat starts
        else:
            self.set_heartbeat(True)

    def _leave_bus(self) -> None:
        # the lock is released before disconnecting: the bus's receive thread may be
        # waiting for it inside a callback, and disconnect() joins that thread
        with self._lock:
            network, self.network, self._pdo_live = self.network, None, False
            if network is None:
                return
            self.node.nmt.stop_heartbeat()
        self.node.remove_network()
        network.disconnect()

    def _on_nmt(self, can_id: int, data: bytes, timestamp: float) -> None:
        # runs after LocalNode's own NMT handler, which has already changed the state
        with self._lock:
            if self.node.nmt.state == "OPERATIONAL" and not self._pdo_live:
                self.node.tpdo.read()  # the mapping the master wrote by SDO
                self.node.rpdo.read()
                for pdo in self.node.rpdo.map.values():
                    if self._on_rpdo not in pdo.callbacks:
                        pdo.add_callback(self._on_rpdo)
                self._pdo_live = True
            elif self.node.nmt.state != "OPERATIONAL":
                self._pdo_live = False

    def _on_rpdo(self, pdo: Any) -> None:
        if not self._pdo_live:
            return
        values = {var.index: var.raw for var in pdo.map}
        with self._lock:
            # targets first, then the controlword: a PDO is applied as one
            for index in sorted(values, key=lambda i: (i & 0x7FF) == c.CONTROLWORD & 0x7FF):
                self._apply(index, values[index])

    def _on_master_heartbeat(self, can_id: int, data: bytes, timestamp: float) -> None:
        self._master_seen_s = time.monotonic()

    def _on_read(self, index: int, subindex: int, od: Any) -> int | None:
        if index not in _LIVE and index - c.AXIS_OFFSET not in _LIVE:
            return None
        axis_no, base = (1, index - c.AXIS_OFFSET) if index >= 0x6800 else (0, index)
        with self._lock:
            axis, actual = self.axes[axis_no], float(self.stage.pos[axis_no])
            return {
                c.STATUSWORD: lambda: axis.statusword(actual),
                c.MODES_DISPLAY: lambda: axis.mode,
                c.MODES_OF_OPERATION: lambda: axis.mode,
                c.POSITION_ACTUAL_NM: lambda: c.um_to_nm(actual),
                c.CONTROLWORD: lambda: axis.controlword,
                c.TARGET_POSITION_NM: lambda: axis.target_nm,
                c.PROFILE_VELOCITY_NM_S: lambda: axis.profile_velocity_nm_s,
            }[base]()

    def _on_write(self, index: int, subindex: int, od: Any, data: bytes) -> None:
        value = od.decode_raw(data)
        with self._lock:
            if index == c.HEARTBEAT_CONSUMER and subindex == 1:
                self._watch_master(value)
            elif index >= 0x6000:
                self._apply(index, value, subindex)

    def _watch_master(self, value: int) -> None:
        if self._master_hb is not None and self.network is not None:
            self.network.unsubscribe(0x700 + self._master_hb[0], self._on_master_heartbeat)
        node, ms = (value >> 16) & 0x7F, value & 0xFFFF
        self._master_hb = (node, ms / 1000.0) if node and ms else None
        self._master_seen_s = time.monotonic()
        if self._master_hb is not None and self.network is not None:
            self.network.subscribe(0x700 + node, self._on_master_heartbeat)

    def _apply(self, index: int, value: int, subindex: int = 0) -> None:
        axis_no, base = (1, index - c.AXIS_OFFSET) if index >= 0x6800 else (0, index)
        axis, actual = self.axes[axis_no], float(self.stage.pos[axis_no])
        if base == c.CONTROLWORD:
            axis.write_controlword(value, actual)
        elif base == c.TARGET_POSITION_NM:
            axis.write_target(value)
        elif base == c.MODES_OF_OPERATION:
            axis.mode = value
        elif base == c.PROFILE_VELOCITY_NM_S:
            axis.profile_velocity_nm_s = value
        elif base == c.SOFTWARE_LIMIT_NM and subindex == 1:
            axis.limit_min_nm = value
        elif base == c.SOFTWARE_LIMIT_NM and subindex == 2:
            axis.limit_max_nm = value

    def _run(self) -> None:
        period_s = 1.0 / self.physics_hz
        last = time.monotonic()
        while not self._stop.wait(period_s):
            now = time.monotonic()
            with self._lock:
                if self.network is None:
                    last = now
                    continue
                self._physics(now - last, now)
                last = now

    def _physics(self, dt_s: float, now: float) -> None:
        if self._master_hb is not None and now - self._master_seen_s > self._master_hb[1]:
            for axis in self.axes:
                if axis.state == c.OPERATION_ENABLED:
                    axis.quick_stop()
                    self.master_quick_stops += 1
        self.stage.set_target(*(axis.step(dt_s) for axis in self.axes))
        self.stage.advance(min(dt_s, 0.05))
        if self._pdo_live and now >= self._next_tpdo_s:
            self._send_tpdos()
            timer_s = (self.node.tpdo.map[1].event_timer or 10) / 1000.0
            self._next_tpdo_s = next_due(self._next_tpdo_s, timer_s, now)  # the timer's rate

    def _send_tpdos(self) -> None:
        for pdo in self.node.tpdo.map.values():
            if not pdo.enabled or not pdo.map:
                continue
            for var in pdo.map:
                var.raw = self._on_read(var.index, var.subindex, var.od)
            pdo.transmit()
