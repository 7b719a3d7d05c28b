"""The monitor's page in a real browser (headless Chromium) on a running simulation graph.

The page keeps its state in the DOM (``<body data-snapshot-seq data-frame-seq
data-plot-points ...>`` and the ``#banner`` element); Chromium's ``--dump-dom`` prints
the DOM after ``--virtual-time-budget`` ms of page time. A stage travel limit small enough
to be reached a few seconds in is the injected fault. ``ULTRAFINE_UPDATE_SCREENSHOT=1``
also writes docs/monitor.png.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from ultrafine.blocks.monitor.recording_view import MONITOR_PORTS

REPO = Path(__file__).resolve().parents[3]
CLI = [sys.executable, "-m", "ultrafine.tools.cli"]
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
]

pytestmark = pytest.mark.skipif(
    not os.access(CHROMIUM, os.X_OK),
    reason="the browser test needs Chromium (Debian: apt-get install chromium); not installed",
)


def chromium(tmp_path: Path, *args: str) -> str:
    profile = tmp_path / f"profile-{time.monotonic_ns()}"  # a fresh user-data dir each time
    result = subprocess.run(
        [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout


def page_state(tmp_path: Path, url: str) -> dict:
    dom = chromium(tmp_path, "--virtual-time-budget=1500", "--dump-dom", url)
    body = re.search(r"<body([^>]*)>", dom).group(1)
    state = {k: v for k, v in re.findall(r'data-([a-z-]+)="([^"]*)"', body)}
    banner = re.search(r'<div id="banner"[^>]*>(.*?)</div>', dom, re.S)
    state["banner_text"] = banner.group(1) if banner else ""
    state["player"] = re.search(r'<div id="player"([^>]*)>', dom).group(1)
    return state


def snapshot(url: str) -> dict:
    with urllib.request.urlopen(url + "snapshot.json", timeout=5) as r:
        return json.loads(r.read())


def wait_for(what, timeout_s: float, *args):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = what(*args)
        if got:
            return got
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what.__name__}")


def test_the_page_updates_live_shows_the_fault_banner_and_plays_the_recording(tmp_path):
    out = tmp_path / "run"
    record = [a for p in MONITOR_PORTS.split() for a in ("--record", p)]
    log = open(tmp_path / "run.log", "w")  # noqa: SIM115 - a pipe nobody reads could fill
    run = subprocess.Popen(
        CLI + ["run", str(REPO / "graphs/sim-closed-loop-monitor.yaml"), "--quiet",
               "--set", "monitor_port=0", "--set", "stage.travel_um=150", "--duration", "16",
               "--out", str(out), *record],
        stdout=subprocess.DEVNULL, stderr=log,
    )  # fmt: skip
    try:
        url_file = out / "monitor_url.txt"
        wait_for(url_file.exists, 20)
        url = url_file.read_text().strip()

        def tracking():
            s = snapshot(url)
            return s.get("health", {}).get("tracker_state") == "tracking" and s["t_s"] > 1.2

        wait_for(tracking, 10)
        # the stage reaches its 150 um limit about 5 s into the circle: a page read on a busy
        # machine, seconds after the tracking began, is still before it (80 um, at 2.8 s,
        # was not: two busy loops beside the suite)
        first = page_state(tmp_path, url)
        assert first["mode"] == "live"
        assert int(first["frame-seq"]) >= 1 and int(first["plot-points"]) > 0
        assert int(first["stage-points"]) > 0
        assert first["banner"] == "0", first["banner_text"]  # all well before the fault

        wait_for(lambda: snapshot(url)["banner"], 10)  # the stage reaches its travel limit
        second = page_state(tmp_path, url)
        assert int(second["snapshot-seq"]) > int(first["snapshot-seq"])
        assert int(second["frame-key"]) > int(first["frame-key"])  # a newer frame drawn
        assert int(second["plot-points"]) > int(first["plot-points"])
        assert int(second["banner"]) >= 1 and "travel limit" in second["banner_text"]
        assert 'style="display' not in second["player"]  # no slider live

        shot = tmp_path / "monitor.png"
        chromium(tmp_path, "--window-size=1280,900", "--virtual-time-budget=1500",
                 f"--screenshot={shot}", url)  # fmt: skip
        assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        if os.environ.get("ULTRAFINE_UPDATE_SCREENSHOT") == "1":
            shutil.copy(shot, REPO / "docs" / "monitor.png")
    finally:
        run.terminate()
        run.wait(timeout=20)
        log.close()

    view = subprocess.Popen(
        CLI + ["view", str(out / "recording.mcap"), "--port", "0"],
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        url = re.search(r"at (http://\S+/)", view.stderr.readline()).group(1)
        recorded = page_state(tmp_path, url)
        assert recorded["mode"] == "recording"
        assert "display: flex" in recorded["player"]  # the time slider is shown
        assert int(recorded["frame-seq"]) >= 1 and int(recorded["plot-points"]) > 0
        assert int(recorded["banner"]) >= 1  # it ends at the travel limit
    finally:
        view.terminate()
        view.wait(timeout=10)
