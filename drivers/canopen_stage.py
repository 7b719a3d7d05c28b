"""Two-axis piezo stage driver over CANopen (CiA 402) with python-can and ``canopen``.

    drv = CanopenStage(StageBusConfig(interface="socketcan", channel="can0"))
    drv.open()                      # NMT, heartbeat, PDO mapping by SDO, enable
    drv.command(3.0, -1.5)          # absolute targets in um
    snap = drv.snapshot()           # actual position (TPDO), power state, flags
    drv.close()

A cycle thread sends one RPDO per axis (controlword + target, integer nm) every
``cycle_ms`` and watches the drive's heartbeat. Safety lives here, whatever upstream
sends (stage_safety.SetpointGuard): travel and rate clamps, NaN/inf rejected, hold after
the command deadline. A lost drive heartbeat sends a quick stop; when the drive is back
it is re-configured, its actual position re-read and held, then re-enabled: no jump.
A drive fault (an EMCY message or FAULT in the statusword) stops the RPDOs, then at most
``max_fault_resets`` resets are tried ``fault_reset_wait_ms`` apart, each followed by the
same re-enable at the actual position; after the last one fails the driver latches until
``acknowledge_fault()`` (drive_faults.FaultSupervisor). A drive that rebooted (its boot-up
message) has lost its position: it is re-enabled where it stands and held, and every
command is refused until ``rereference()`` says the position is known again.
The bus, the object dictionary and the timing are in docs/stage-can.md.
"""

from __future__ import annotations

import dataclasses
import difflib
import threading
import time

import can
import canopen
import numpy as np

from . import cia402 as c
from . import drive_setup
from .cycles import next_due
from .drive_faults import FaultSupervisor
from .stage_safety import SetpointGuard


class StageBusError(OSError):
    """The CAN bus could not be opened, or the drive did not answer (an I/O error: a run
    that meets one prints its message, without a traceback)."""


def check_interface(name: str) -> None:
    """Raise ValueError unless python-can has an interface called ``name`` (a typo in a
    graph is found by ``ultrafine check``, not when the stage starts)."""
    known = sorted(can.interfaces.VALID_INTERFACES)
    if name not in known:
        close = difflib.get_close_matches(name, known, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"python-can has no interface {name!r}{hint}; known: {', '.join(known)}")


@dataclasses.dataclass
class StageBusConfig:
    interface: str = "virtual"  # python-can interface: socketcan on a Jetson
    channel: str = "can0"
    bitrate: int | None = None  # socketcan takes it from `ip link`; others may need it
    node_id: int = 5  # the drive
    master_id: int = 1  # our own heartbeat is sent as node master_id
    mode: str = "flexure"  # flexure: CSP, stepper: Profile Position
    travel_um: float = 50.0  # +- from the centre
    max_speed_um_s: float = 500.0  # per axis
    command_deadline_ms: float = 200.0
    heartbeat_ms: int = 50  # producer period, both ways
    heartbeat_lost_ms: int = 150  # silence after which either side counts the other lost
    cycle_ms: float = 5.0  # RPDO period
    tpdo_ms: int = 5  # drive's TPDO event timer
    sdo_timeout_s: float = 0.3
    enable_timeout_s: float = 2.0
    max_fault_resets: int = 3  # then latched until acknowledge_fault()
    fault_reset_wait_ms: float = 100.0  # after a fault, and between resets
    max_reenable_tries: int = 10  # failed re-enables in a row before latching (row 7)
    reenable_wait_ms: float = 200.0  # between re-enable tries


@dataclasses.dataclass
class StageSnapshot:
    x_um: float  # actual, from the newest TPDO
    y_um: float
    setpoint_x_um: float
    setpoint_y_um: float
    states: tuple[str, str]  # CiA 402 power state per axis
    online: bool  # drive heartbeat fresh and drive enabled by us
    holding: bool  # no fresh command: set-point frozen
    at_limit: tuple[bool, bool]
    fault: bool = False  # a drive fault is being handled (nothing is sent)
    fault_latched: bool = False  # resets used up: waiting for acknowledge_fault()
    referenced: bool = True  # False after a drive reboot until rereference()


class CanopenStage:
    """The driver; thread-safe ``command`` and ``snapshot``."""

    def __init__(self, cfg: StageBusConfig, on_warning=None) -> None:
        if cfg.mode not in ("stepper", "flexure"):
            raise ValueError(f"mode must be stepper or flexure, got {cfg.mode!r}")
        self.cfg = cfg
        self._warn = on_warning or (lambda message: None)
        self.guard = SetpointGuard(
            cfg.travel_um,
            cfg.max_speed_um_s,
            cfg.command_deadline_ms,
            max_step_s=2 * cfg.cycle_ms / 1000.0,
        )
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._actual_um = np.zeros(2)
        self._status = [0, 0]
        self._drive_seen_s = 0.0
        self._booted = False  # a boot-up message: the drive lost its configuration
        self.referenced = True  # the position is known (False from a reboot to rereference)
        self.unreferenced_commands = 0  # commands refused while the position was unknown
        self.reenable_failures = 0  # in a row; at max_reenable_tries: latched
        self.reenable_latched = False
        self.bus_errors = 0  # sends the interface refused (bus-off, a failed adapter)
        self._retry_s = 0.0
        self.online = False
        self.quick_stops = 0
        self.reconnects = 0
        self._pp_edge = False
        self.faults = FaultSupervisor(cfg.max_fault_resets, cfg.fault_reset_wait_ms / 1000.0)
        self._fault_seen: int | None = None  # EMCY code (-1: statusword) not yet handled
        self._latched_nm: list[int] | None = None
        self.network: canopen.Network | None = None
        self._thread: threading.Thread | None = None

    # ---- public -------------------------------------------------------------------------
    def open(self) -> None:
        cfg = self.cfg
        kwargs = {} if cfg.bitrate is None else {"bitrate": cfg.bitrate}
        self.network = canopen.Network()
        self.network.NOTIFIER_CYCLE = 0.05  # receive poll: bounds how long close() waits
        try:
            self.network.connect(interface=cfg.interface, channel=cfg.channel, **kwargs)
        except Exception as exc:  # python-can raises many types (OSError, CanError, ...)
            self.network = None
            raise StageBusError(
                f"cannot open CAN bus interface={cfg.interface!r} channel={cfg.channel!r}: {exc}"
            ) from None
        self.node = self.network.add_node(cfg.node_id, c.eds_path())
        self.node.sdo.RESPONSE_TIMEOUT = cfg.sdo_timeout_s
        self.node.nmt.add_heartbeat_callback(self._on_heartbeat)
        self.node.emcy.add_callback(self._on_emcy)
        for n in (1, 2):
            self.node.tpdo.map[n].add_callback(self._on_tpdo)
        self._heartbeat = self.network.send_periodic(
            0x700 + cfg.master_id, [0x05], cfg.heartbeat_ms / 1000.0
        )
        try:
            self._bring_up()
        except Exception as exc:
            self.close()
            raise StageBusError(
                f"no working drive at node {cfg.node_id} on interface={cfg.interface!r} "
                f"channel={cfg.channel!r}: {type(exc).__name__}: {exc}"
            ) from None
        self._drive_seen_s = time.monotonic()
        self.online = True
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="canopen-stage", daemon=True)
        self._thread.start()

    def command(self, x_um: float, y_um: float) -> bool:
        """An absolute target (um); False when rejected as NaN/inf, or while the position
        is unknown after a drive reboot (both counted)."""
        with self._lock:
            if not self.referenced:
                self.unreferenced_commands += 1
                return False
            return self.guard.accept(x_um, y_um, time.monotonic())

    def rereference(self) -> bool:
        """After a drive reboot: the position is established again (fault row 9), here as
        homing on the current position (CiA 402 method 37): the operator or the GNC has
        found where the stage is (by the star image, or a homing run) and commands are
        taken again, from where it stands. False when the drive is not enabled yet."""
        with self._lock:
            if self.referenced or not self.online:
                return False
            self.guard.reset(self._actual_um.copy(), time.monotonic())
            self.referenced = True
        self._warn("stage re-referenced at its current position: commands taken again")
        return True

    def snapshot(self) -> StageSnapshot:
        with self._lock:
            sp = self.guard.setpoint_um
            return StageSnapshot(
                float(self._actual_um[0]),
                float(self._actual_um[1]),
                float(sp[0]),
                float(sp[1]),
                (c.state_of(self._status[0]), c.state_of(self._status[1])),
                self.online,
                self.guard.holding,
                tuple(bool(abs(v) >= self.cfg.travel_um - 1e-6) for v in sp),
                self.faults.active,
                self.faults.latched or self.reenable_latched,
                self.referenced,
            )

    def acknowledge_fault(self) -> bool:
        """The operator's go-ahead after a latched fault: the resets start again (a fresh
        budget of ``max_fault_resets``). False when no fault was latched."""
        with self._lock:
            ok = self.faults.acknowledge(time.monotonic())
            if self.reenable_latched:  # the re-enable tries start again
                self.reenable_latched, self.reenable_failures, ok = False, 0, True
        if ok:
            self._warn("drive fault acknowledged by the operator: resetting")
        return ok

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self.network is None:
            return
        try:
            if self.online:  # leave the axes powered but not moving
                self._send(c.CW_SWITCH_ON)
            self.node.nmt.state = "PRE-OPERATIONAL"
        except Exception:  # closing a bus that already failed must not raise
            pass
        try:  # a bus that failed (bus-off, a removed adapter) still closes
            self._heartbeat.stop()
            self.network.disconnect()
        except can.CanError:
            pass
        self.network = None

    # ---- bring-up -----------------------------------------------------------------------
    def _bring_up(self) -> None:
        node, cfg = self.node, self.cfg
        self._booted = False
        node.nmt.state = "PRE-OPERATIONAL"
        drive_setup.configure(node, cfg)
        actual = drive_setup.read_actual_um(node)
        with self._lock:
            self._actual_um = np.array(actual)
            self.guard.reset(np.array(actual), time.monotonic())
        # target = actual before enabling: CSP follows 0x607A from the first cycle
        drive_setup.write_targets_nm(node, [c.um_to_nm(v) for v in actual])
        self._latched_nm = [c.um_to_nm(v) for v in actual]
        node.nmt.state = "OPERATIONAL"
        drive_setup.enable(node, cfg.enable_timeout_s)
        with self._lock:  # a TPDO from before the reset must not count as a new fault
            self._status = [c.STATE_BITS[c.OPERATION_ENABLED]] * 2
            self._fault_seen = None

    # ---- cycle --------------------------------------------------------------------------
    def _run(self) -> None:
        period_s = self.cfg.cycle_ms / 1000.0
        due_s = time.monotonic() + period_s
        # wait until the next cycle is due, not a period after this one ended: otherwise
        # the cycle's own work (about 1 ms) is added to every period (5 ms: 161 Hz, not 200)
        while not self._stop.wait(max(due_s - time.monotonic(), 0.0)):
            now = time.monotonic()
            due_s = next_due(due_s, period_s, now)
            try:
                self._cycle(now)
            except can.CanError as exc:  # bus-off or a failed interface: hold, retry later
                self.bus_errors += 1
                if self.online or self.bus_errors == 1:
                    self._warn(f"CAN bus error: {exc}: holding, re-enable when it answers")
                self.online = False
                self._retry_s = now + self.cfg.reenable_wait_ms / 1000.0

    def _cycle(self, now: float) -> None:
        fresh = now - self._drive_seen_s <= self.cfg.heartbeat_lost_ms / 1000.0
        if self._fault_seen is not None and fresh and not self._booted:
            self._enter_fault(now)
        if self.faults.active:
            if fresh and self.faults.due(now):
                self._try_fault_reset(now)
            return  # faulted or latched: no RPDO, no new target
        if self.online and (not fresh or self._booted):
            self.online = False
            self.quick_stops += 1
            self._warn(
                "drive heartbeat lost: quick stop"
                if not fresh
                else "drive rebooted: quick stop until re-enabled"
            )
            with self._lock:
                held = [c.um_to_nm(v) for v in self.guard.setpoint_um]
            self._send(c.CW_QUICK_STOP, held)
        elif self.online:
            with self._lock:
                setpoint = self.guard.step(now)
            self._send(c.CW_ENABLE_OPERATION, [c.um_to_nm(v) for v in setpoint])
        elif fresh and now >= self._retry_s and not self.reenable_latched:
            self._try_reenable(now)

    def _try_reenable(self, now: float) -> None:
        """The drive is back: bring it up where it stands. Failures (SDO timeouts, a drive
        not ready) are retried ``reenable_wait_ms`` apart, at most ``max_reenable_tries``
        in a row; then latched until ``acknowledge_fault()``."""
        try:
            self._bring_up()
        except drive_setup.DriveFault:  # back, but faulted: the capped resets
            self._fault_seen = -1
            return
        except Exception as exc:
            self.reenable_failures += 1
            if self.reenable_failures >= self.cfg.max_reenable_tries:
                self.reenable_latched = True
                self._warn(
                    f"re-enable failed {self.reenable_failures} times in a row "
                    f"({type(exc).__name__}: {exc}): latched, waiting for the operator "
                    "(acknowledge_fault)"
                )
            else:
                self._warn(f"re-enable failed: {type(exc).__name__}: {exc}")
                self._retry_s = now + self.cfg.reenable_wait_ms / 1000.0
            return
        self.online = True
        self.reconnects += 1
        self.reenable_failures = 0
        if not self.referenced:
            self._warn("drive back after a reboot: enabled, held until rereference()")
        else:
            self._warn("drive back: position re-read, re-enabled at the actual position")

    def _enter_fault(self, now: float) -> None:
        code, self._fault_seen = self._fault_seen, None
        with self._lock:
            new = self.faults.on_fault(now, None if code == -1 else code)
        if new:
            self.online = False
            what = "FAULT in the statusword" if code == -1 else f"EMCY 0x{code:04X}"
            self._warn(f"drive fault ({what}): stopped, up to {self.cfg.max_fault_resets} resets")

    def _try_fault_reset(self, now: float) -> None:
        n = self.faults.attempt()
        try:
            drive_setup.reset_faults(self.node)
            self._bring_up()  # position re-read, held there, re-enabled: no jump
        except Exception as exc:
            if self.faults.failed(time.monotonic()):
                self._warn(
                    f"drive fault persists after {n} resets ({type(exc).__name__}: {exc}): "
                    "latched, waiting for the operator (acknowledge_fault)"
                )
            return
        with self._lock:
            self.faults.cleared()
        self.online = True
        self._warn(f"drive fault cleared by reset {n}: re-enabled at the actual position")

    def _send(self, cw: int, targets_nm: list[int] | None = None) -> None:
        if targets_nm is None:
            targets_nm = self._latched_nm or [0, 0]
        if self.cfg.mode == "stepper" and cw == c.CW_ENABLE_OPERATION:
            # Profile Position: a new target is taken on a rising edge of bit 4; alternate
            # edge and rest frames so every change gets its own edge (bit 6 stays 0)
            cw |= c.CW_CHANGE_IMMEDIATELY
            if not self._pp_edge and targets_nm != self._latched_nm:
                cw |= c.CW_NEW_SETPOINT
                self._latched_nm = list(targets_nm)
                self._pp_edge = True
            else:
                self._pp_edge = False
        for axis in (0, 1):
            pdo = self.node.rpdo.map[axis + 1]
            pdo.map[0].raw = cw
            pdo.map[1].raw = targets_nm[axis]
            pdo.transmit()

    def _on_heartbeat(self, state: int) -> None:
        if state == 0:  # boot-up: configuration and position are gone
            self._booted = True
            with self._lock:
                self.referenced = False
        self._drive_seen_s = time.monotonic()

    def _on_emcy(self, entry) -> None:
        if entry.code & 0xFF00:  # 0x00xx is "error reset / no error"
            self._fault_seen = entry.code

    def _on_tpdo(self, pdo) -> None:
        axis = 0 if pdo.cob_id == self.node.tpdo.map[1].cob_id else 1
        with self._lock:
            self._status[axis] = pdo.map[0].raw
            if self.online and c.state_of(pdo.map[0].raw) == c.FAULT:
                self._fault_seen = self._fault_seen or -1
            self._actual_um[axis] = pdo.map[1].raw / 1000.0
