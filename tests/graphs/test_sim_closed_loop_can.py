"""graphs/sim-closed-loop-can.yaml takes a real bus by its vars: `ultrafine check` validates
the real drive's settings without opening the bus (this machine has no CAN at all), and
refuses what cannot work, naming it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

GRAPH = Path(__file__).resolve().parents[2] / "graphs" / "sim-closed-loop-can.yaml"
CHECK = [sys.executable, "-m", "ultrafine.tools.cli", "check", str(GRAPH)]


def _check(*sets: str) -> subprocess.CompletedProcess:
    args = CHECK + [arg for s in sets for arg in ("--set", s)]
    return subprocess.run(args, capture_output=True, text=True, timeout=120)


def test_the_real_drive_validates_without_opening_the_bus():
    done = _check("interface=socketcan", "channel=can0", "simulate_drive=false", "node_id=12",
                  "bitrate=1000000")  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "ok (12 blocks" in done.stdout


def test_settings_that_cannot_work_are_named():
    done = _check("interface=socketcan", "channel=can0")  # the simulated drive is the default
    assert done.returncode == 2 and "simulate_drive needs interface: virtual" in done.stderr
    done = _check("interface=sockecan", "simulate_drive=false")
    assert done.returncode == 2 and "did you mean 'socketcan'?" in done.stderr
    done = _check("master_id=5")
    assert done.returncode == 2 and "master_id and node_id are both 5" in done.stderr
    done = _check("node_id=128")
    assert done.returncode == 2 and "node_id" in done.stderr
