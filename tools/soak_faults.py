"""Faults from the matrix (docs/faults.md), injected at random into a running closed loop.

A seeded ``plan`` lays out non-overlapping fault windows in graph time; ``FaultInjector``
taps the camera's event packets and the PID's commands (it replaces an output's sinks by
one that changes what passes during a window) and schedules the drive-side faults on the
engine's own loop, so every fault happens at an exact graph time:

- ``occlusion``: no events at all (rows 1 and 3: a quiet scene, or no stars in view);
- ``flash``: one packet with ~200 000 events all over the sensor (row 2);
- ``cosmic_rays``: bright streaks of a few tens of pixels at single instants (row 2);
- ``hot_pixels``: five pixels firing at 2 kHz (row 2);
- ``duplicate_commands``: every command delivered twice, the copy 5 ms late (row 13);
- ``reordered_commands``: each command's predecessor delivered again 5 ms after it (row 13);
- ``stage_limit``: the commands pushed 100 um beyond the stage's travel (row 4);
- real time, CAN graph: ``drive_fault`` (EMCY, one reset clears it, row 8),
  ``heartbeat_loss`` (the drive's heartbeat stops for the window, row 7) and ``pause``
  (the loop's thread sleeps 300 ms, a GC pause: row 11).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from ultrafine.blocks.messages.events import EVENT_DTYPE, EventPacket
from ultrafine.blocks.messages.stage import StageCommand

EVENT_FAULTS = ("occlusion", "flash", "cosmic_rays", "hot_pixels")
COMMAND_FAULTS = ("duplicate_commands", "reordered_commands", "stage_limit")
DRIVE_FAULTS = ("drive_fault", "heartbeat_loss", "pause")
LATE_US = 5000  # duplicated and reordered commands arrive this late
_LENGTH_S = {  # (shortest, longest) window per kind
    "occlusion": (0.5, 5.0),
    "flash": (0.1, 0.1),
    "cosmic_rays": (1.0, 3.0),
    "hot_pixels": (2.0, 10.0),
    "duplicate_commands": (1.0, 5.0),
    "reordered_commands": (1.0, 5.0),
    "stage_limit": (3.0, 8.0),
    "drive_fault": (0.1, 0.1),
    "heartbeat_loss": (0.3, 0.6),
    "pause": (0.3, 0.3),
}


@dataclasses.dataclass
class Fault:
    kind: str
    start_us: int
    end_us: int


def plan(
    kinds: tuple[str, ...], duration_s: float, seed: int, gap_s=(20.0, 60.0), warmup_s=10.0
) -> list[Fault]:
    """Faults of random kinds, ``gap_s`` apart (uniform) after ``warmup_s``, in order."""
    rng = np.random.default_rng(seed)
    faults, t = [], warmup_s
    while True:
        kind = str(rng.choice(kinds))
        length = rng.uniform(*_LENGTH_S[kind])
        if t + length >= duration_s - 5.0:
            return faults
        faults.append(Fault(kind, int(t * 1e6), int((t + length) * 1e6)))
        t += length + rng.uniform(*gap_s)


class FaultInjector:
    """Wires a fault plan into an engine whose graph is sim-closed-loop's (or -can's)."""

    def __init__(self, engine: Any, faults: list[Fault], seed: int) -> None:
        self.engine, self.faults, self.rng = engine, faults, np.random.default_rng(seed + 1)
        self.clock = engine.clock
        self._last: StageCommand | None = None  # reordered: the one before, sent again late
        self._flashed: set[int] = set()
        self.travel_um = float(getattr(engine.blocks["stage"], "travel_um", 500.0))
        _tap(engine.blocks["camera"]._outputs["events"], self._events)
        self._send_commands = _tap(engine.blocks["pid"]._outputs["command"], self._commands)
        for f in faults:
            if f.kind in DRIVE_FAULTS:
                engine.scheduler.call_at(f.start_us, self._drive, f)
                if f.kind == "heartbeat_loss":
                    engine.scheduler.call_at(f.end_us, self._heartbeat_back, f)

    def active(self, kinds: tuple[str, ...]) -> Fault | None:
        now = self.clock.now_us()
        for f in self.faults:  # few hundred at most, in order
            if f.start_us > now:
                return None
            if f.kind in kinds and now < f.end_us:
                return f
        return None

    # ---- the camera ---------------------------------------------------------------------
    def _events(self, p: EventPacket) -> list[EventPacket]:
        f = self.active(EVENT_FAULTS)
        if f is None:
            return [p]
        if f.kind == "occlusion":
            extra, keep = np.zeros(0, EVENT_DTYPE), False
        elif f.kind == "flash":
            if f.start_us in self._flashed:
                return [p]
            self._flashed.add(f.start_us)
            extra, keep = self._scatter(p, 200_000, spread_us=2000), True
        elif f.kind == "cosmic_rays":
            extra, keep = self._streaks(p, 10), True
        else:
            extra, keep = self._hot(p), True
        ev = np.concatenate([p.events, extra]) if keep else extra
        ev = ev[np.argsort(ev["t"], kind="stable")]
        return [dataclasses.replace(p, events=ev)]

    def _scatter(self, p: EventPacket, n: int, spread_us: int) -> np.ndarray:
        ev = np.zeros(n, EVENT_DTYPE)
        ev["x"] = self.rng.integers(0, p.width, n)
        ev["y"] = self.rng.integers(0, p.height, n)
        ev["p"] = 1
        t0 = self.rng.integers(p.t_start_us, max(p.t_end_us - spread_us, p.t_start_us + 1))
        ev["t"] = np.sort(t0 + self.rng.integers(0, spread_us, n))
        return ev

    def _streaks(self, p: EventPacket, n: int) -> np.ndarray:
        parts = []
        for _ in range(n):
            length = int(self.rng.integers(10, 40))
            x0, y0 = self.rng.uniform(0, p.width), self.rng.uniform(0, p.height)
            ang = self.rng.uniform(0, np.pi)
            ev = np.zeros(length, EVENT_DTYPE)
            ev["x"] = np.clip(x0 + np.arange(length) * np.cos(ang), 0, p.width - 1)
            ev["y"] = np.clip(y0 + np.arange(length) * np.sin(ang), 0, p.height - 1)
            ev["p"] = 1
            ev["t"] = self.rng.integers(p.t_start_us, p.t_end_us)
            parts.append(ev)
        return np.concatenate(parts)

    def _hot(self, p: EventPacket) -> np.ndarray:
        pix = np.random.default_rng(7).integers(0, (p.width, p.height), (5, 2))  # the same 5
        times = np.arange(p.t_start_us, p.t_end_us, 500)
        ev = np.zeros(len(pix) * len(times), EVENT_DTYPE)
        ev["x"] = np.repeat(pix[:, 0], len(times))
        ev["y"] = np.repeat(pix[:, 1], len(times))
        ev["t"] = np.tile(times, len(pix))
        ev["p"] = 1
        return ev

    # ---- the commands -------------------------------------------------------------------
    def _commands(self, cmd: StageCommand) -> list[StageCommand]:
        """Duplicates and older commands arrive ``LATE_US`` after the command they follow
        (a link that replays or reorders), so the stage sees them after the newer one."""
        f = self.active(COMMAND_FAULTS)
        last, self._last = self._last, cmd
        if f is None:
            return [cmd]
        late = self.clock.now_us() + LATE_US
        if f.kind == "duplicate_commands":
            self.engine.scheduler.call_at(late, self._send_commands, cmd)
        elif f.kind == "reordered_commands" and last is not None:
            self.engine.scheduler.call_at(late, self._send_commands, last)
        elif f.kind == "stage_limit":
            return [dataclasses.replace(cmd, x_um=self.travel_um + 100.0, vx_um_s=0.0)]
        return [cmd]

    # ---- the drive (CAN graph, real time) -----------------------------------------------
    def _drive(self, f: Fault) -> None:
        sim = getattr(self.engine.blocks["stage"], "_sim", None)
        if f.kind == "pause":
            time.sleep((f.end_us - f.start_us) / 1e6)  # the loop's thread stalls
        elif sim is not None and f.kind == "drive_fault":
            sim.inject_fault(code=0x2310, resets_to_clear=1)
        elif sim is not None and f.kind == "heartbeat_loss":
            sim.set_heartbeat(False)

    def _heartbeat_back(self, f: Fault) -> None:
        sim = getattr(self.engine.blocks["stage"], "_sim", None)
        if sim is not None:
            sim.set_heartbeat(True)


def _tap(output: Any, change):
    """Put ``change(msg) -> [msgs]`` between an output and every edge it feeds; returns
    the function that sends a message to those edges unchanged."""
    sinks = list(output._sinks)

    def send(msg: Any) -> None:
        for sink in sinks:
            sink(msg)

    def deliver(msg: Any) -> None:
        for m in change(msg):
            for sink in sinks:
                sink(m)

    output._sinks[:] = [deliver]
    return send
