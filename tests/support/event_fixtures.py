"""Where the real recorded event files are, and the one way tests skip without them.

They live in ``../shared/fixtures/events/`` next to the checkout (not in the repository);
``ULTRAFINE_FIXTURES`` names another fixtures folder (its ``events/`` is used), which is how
a test sees what a checkout without them sees. Every skip for a missing recording gives a
reason that contains ``SHOWN``, so that ``tests/conftest.py`` can count them in the summary.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
_OVERRIDE = os.environ.get("ULTRAFINE_FIXTURES")
FIXTURES = Path(_OVERRIDE) if _OVERRIDE else REPO.parent / "shared" / "fixtures"
EVENTS = FIXTURES / "events"
#: The folder as the skip reasons and the summary name it.
SHOWN = f"{EVENTS}/" if _OVERRIDE else "../shared/fixtures/events/"
WHAT = "the real recorded event files"


def reason(name: str | None = None) -> str:
    """Why a test that needs ``name`` (or the folder) cannot run here."""
    if name is None or not EVENTS.is_dir():
        return f"{SHOWN} not found ({WHAT})"
    return f"{name} not in {SHOWN}"


def need(path: Path) -> Path:
    """``path`` (a file in ``EVENTS``) if it is there; the test is skipped if not."""
    __tracebackhide__ = True  # the skip is reported at the test, not here
    if not path.exists():
        pytest.skip(reason(path.name))
    return path
