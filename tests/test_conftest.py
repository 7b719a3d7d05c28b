"""The summary line of tests skipped without the real recorded event files (tests/conftest.py)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from event_fixtures import EVENTS

REPO = Path(__file__).resolve().parents[1]
# Two tests that need recorded files (need() skips them without).
TESTS = [
    "tests/drivers/eventfiles/test_formats.py::test_dat_fixture",
    "tests/blocks/io/test_event_file_source.py::test_start_and_end_are_file_times",
]


def pytest_in_child(fixtures: Path | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "ULTRAFINE_FIXTURES"}
    if fixtures is not None:
        env["ULTRAFINE_FIXTURES"] = str(fixtures)
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *TESTS],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_skips_without_the_fixtures_folder_are_counted_in_one_line(tmp_path):
    result = pytest_in_child(tmp_path / "nowhere")
    assert result.returncode == 0, result.stdout + result.stderr
    folder = tmp_path / "nowhere" / "events"
    expected = f"2 tests skipped: {folder}/ not found (the real recorded event files)"
    assert result.stdout.splitlines().count(expected) == 1, result.stdout
    assert "2 skipped" in result.stdout


def test_missing_files_in_the_folder_are_counted_too(tmp_path):
    (tmp_path / "events").mkdir()
    result = pytest_in_child(tmp_path)
    folder = tmp_path / "events"
    line = f"2 tests skipped: files missing from {folder}/ (the real recorded event files)"
    assert line in result.stdout.splitlines(), result.stdout


@pytest.mark.skipif(not EVENTS.is_dir(), reason="needs the fixtures to show no line")
def test_no_line_when_the_fixtures_are_there():
    result = pytest_in_child(None)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "tests skipped" not in result.stdout and "2 passed" in result.stdout
