"""The open-loop graphs from the command line, end to end on the simulator."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

CLI = [sys.executable, "-m", "ultrafine.tools.cli"]
KEYS = {
    "rmse_arcsec",
    "rmse_x_arcsec",
    "rmse_y_arcsec",
    "max_error_arcsec",
    "tracked_fraction",
    "batches",
}


def run(repo, tmp_path, graph, *sets):
    out = tmp_path / "run"
    args = CLI + ["run", str(repo / "graphs" / graph), "--out", str(out), "--quiet"]
    for s in sets:
        args += ["--set", s]
    result = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return json.loads((out / "metrics.json").read_text()), out


@pytest.mark.parametrize("graph", ["sim-open-loop.yaml", "sim-open-loop-v2.yaml"])
def test_ten_hz_estimates_track_the_circle(repo, tmp_path, graph):
    m, out = run(repo, tmp_path, graph, "trajectory=circle", "noise=1e-8", "duration_s=6")
    assert KEYS <= set(m)
    assert m["batches"] == 54 and m["tracked_fraction"] == 1.0  # windows ending after 0.5 s
    assert m["rmse_arcsec"] < 2.0  # the full-length target is 1 arcsec (docs/results.md)
    with open(out / "trajectory.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["t_us", "est_x_px", "est_y_px", "true_x_px", "true_y_px"]
    assert len(rows) == 54


def test_high_frequency_mode_tracks_the_1e6_jitter(repo, tmp_path):
    m, _ = run(repo, tmp_path, "sim-high-frequency.yaml", "noise=1e-6", "duration_s=3")
    assert KEYS <= set(m) and m["tracked_fraction"] > 0.95
    assert m["rmse_arcsec"] < 10.0  # the jitter itself is 84 arcsec per axis


@pytest.mark.parametrize(
    "graph", ["sim-open-loop.yaml", "sim-open-loop-v2.yaml", "sim-high-frequency.yaml"]
)
def test_graphs_validate_with_the_shared_vars(repo, graph):
    for sets in (["trajectory=square", "noise=1e-9"], ["trajectory=linear", "noise=0"]):
        args = CLI + ["check", str(repo / "graphs" / graph)]
        for s in sets + ["ra_deg=120", "dec_deg=-30", "seed=3", "duration_s=5"]:
            args += ["--set", s]
        assert subprocess.run(args, capture_output=True, timeout=60).returncode == 0
