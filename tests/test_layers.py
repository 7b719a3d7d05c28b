"""The layers of docs/architecture.md hold: `lint-imports` checks the contracts in
pyproject.toml (tools -> blocks -> runtime | drivers; blocks import neither zenoh nor
python-can). A wrong arrow fails the suite, and so CI."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_import_contracts_are_kept():
    lint = shutil.which("lint-imports", path=str(Path(sys.executable).parent)) or "lint-imports"
    done = subprocess.run([lint], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "0 broken" in done.stdout
