"""The reports' provenance: the commit that ran, and whether the checkout had changes."""

from __future__ import annotations

import os
import shutil

import pytest

from ultrafine.tools.repo_info import REPO, git_commit


def test_git_commit_ignores_excluded_outputs_and_paths_outside_the_checkout(tmp_path):
    before = git_commit()
    if before.startswith("unknown"):
        pytest.skip("not a git checkout")
    assert git_commit(exclude=(tmp_path,)) == before  # outside the repo: not an error
    out = REPO / f".test-outputs-{os.getpid()}"
    try:
        out.mkdir()
        (out / "report.md").write_text("a report's own output\n")
        assert git_commit(exclude=(out,)) == before
        assert git_commit().endswith("with uncommitted changes")
    finally:
        shutil.rmtree(out, ignore_errors=True)
