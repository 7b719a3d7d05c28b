"""Test helpers for the CAN stage tests: bounded waits and a steady command stream."""

from __future__ import annotations

import time

from ultrafine.drivers.canopen_stage import CanopenStage


def wait_for(predicate, timeout_s: float = 3.0, what: str = "condition") -> None:
    """Poll until ``predicate()`` is true; fail the test (never hang) after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.005)


def keep_commanding(drv: CanopenStage, x_um: float, y_um: float, seconds: float) -> None:
    """Send the same absolute command every 10 ms (as a control loop would)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        drv.command(x_um, y_um)
        time.sleep(0.01)
