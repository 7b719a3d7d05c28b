"""Shared test set-up: helper blocks importable in this process and in child processes, and
one summary line for the tests skipped without the recorded event files."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

HELPERS = Path(__file__).parent / "helpers"
SUPPORT = Path(__file__).parent / "support"  # event_fixtures: where the recordings are
REPO = Path(__file__).resolve().parent.parent

sys.path.insert(0, str(HELPERS))
sys.path.insert(0, str(SUPPORT))
os.environ["PYTHONPATH"] = os.pathsep.join(
    [str(HELPERS)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
)


@pytest.fixture
def repo() -> Path:
    """The repository root (graphs/ lives there)."""
    return REPO


def pytest_terminal_summary(terminalreporter) -> None:
    """One line for the tests skipped because the real recorded event files are not here."""
    from event_fixtures import EVENTS, SHOWN, WHAT

    n = 0
    for report in terminalreporter.stats.get("skipped", []):
        longrepr = report.longrepr
        text = longrepr[2] if isinstance(longrepr, tuple) else str(longrepr)
        n += SHOWN in text
    if n:
        tests = f"{n} test{'s' if n != 1 else ''} skipped"
        if EVENTS.is_dir():
            terminalreporter.write_line(f"{tests}: files missing from {SHOWN} ({WHAT})")
        else:
            terminalreporter.write_line(f"{tests}: {SHOWN} not found ({WHAT})")
