"""Where the checkout is, and which commit of it ran (the reports' provenance)."""

from __future__ import annotations

import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
GRAPHS = REPO / "graphs"


def git_commit(exclude: tuple[Path, ...] = ()) -> str:
    """The checkout's HEAD (12 hex digits), noting uncommitted changes (other than in the
    ``exclude`` paths: a report's own outputs, say)."""
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "--short=12", "HEAD"],
            cwd=REPO,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        inside = [Path(p).resolve() for p in exclude]  # git refuses paths outside the repo
        skip = [f":(exclude){p}" for p in inside if p.is_relative_to(REPO.resolve())]
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", str(REPO), *skip],
            cwd=REPO,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    if dirty:
        return f"{sha} with uncommitted changes"
    return sha
