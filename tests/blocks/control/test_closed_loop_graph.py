"""The closed loop on the simulated stage, from the command line."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

CLI = [sys.executable, "-m", "ultrafine.tools.cli"]


@pytest.mark.parametrize("graph", ["sim-closed-loop.yaml", "sim-closed-loop-v2.yaml"])
def test_closed_loop_holds_the_image_and_reports(repo, tmp_path, graph):
    out = tmp_path / "run"
    result = subprocess.run(
        CLI
        + [
            "run",
            str(repo / "graphs" / graph),
            "--set",
            "duration_s=6",
            "--out",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    m = json.loads((out / "metrics.json").read_text())
    for key in (
        "sigma_x_arcsec",
        "sigma_y_arcsec",
        "sigma_x_measured_arcsec",
        "sigma_y_measured_arcsec",
        "rms_radial_arcsec",
        "settle_time_s",
        "saturated_fraction",
    ):
        assert key in m
    # uncorrected, the circle moves the image 150 arcsec in these 6 s
    assert m["rms_radial_arcsec"] < 10.0 and m["saturated_fraction"] == 0.0
    with open(out / "residual.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == [
        "t_us",
        "err_x_arcsec",
        "err_y_arcsec",
        "cmd_x_um",
        "cmd_y_um",
        "stage_x_um",
        "stage_y_um",
    ]
    # the circle's x is 180 (cos(wt) - 1) arcsec: -60 arcsec, -14 px, at 6 s; the sensor
    # follows the image, so the stage is near -14 x 4.86 um
    assert -80 < float(rows[-1]["stage_x_um"]) < -55


# 5 stars and a tenth of the background events: the loop's real-time work is then a
# fraction of a core (the batcher and median filter 0.4 ms a window, not 4 and 3.3)
LIGHT_SKY = ["--set", "camera.mag_limit=9", "--set", "camera.shot_rate_hz=0.005",
             "--set", "camera.leak_rate_hz=0.003"]  # fmt: skip


def test_the_can_graph_gives_the_metrics_of_the_direct_graph(repo, tmp_path):
    metrics = {}
    # the CAN graph's bus and node ids are vars: other ids than the defaults, on a channel
    # of this test's own. The master cycles at 200 Hz, not the graph's 1 kHz: 1 kHz of master
    # and simulated drive in one Python process wants a core to itself, and beside a busy
    # one it slipped half its cycles (sigma 3.3 arcsec against 1.3 at 200 Hz, one busy loop
    # beside, this 2-core machine); the test is of the CAN path, not of spare CPU. Scored
    # from 4 s of 8: on a busy machine a real-time run's first seconds go to loading (the
    # camera's first tick took seconds beside two busy loops, and a 5 s run scored from 2 s
    # had no estimates at all)
    can_sets = ["node_id=9", "master_id=3", f"channel=uf-graph-{tmp_path.name}",
                "stage.rate_hz=200"]  # fmt: skip
    for graph, sets in (("sim-closed-loop.yaml", []), ("sim-closed-loop-can.yaml", can_sets)):
        out = tmp_path / graph
        result = subprocess.run(
            CLI
            + ["run", str(repo / "graphs" / graph), "--set", "duration_s=8"]
            + ["--set", "evaluation.settle_s=4"] + LIGHT_SKY
            + [arg for s in sets for arg in ("--set", s)]
            + ["--out", str(out), "--quiet"],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert result.returncode == 0, result.stderr
        metrics[graph] = json.loads((out / "metrics.json").read_text())
    direct, can = metrics["sim-closed-loop.yaml"], metrics["sim-closed-loop-can.yaml"]
    for key in ("sigma_x_arcsec", "sigma_y_arcsec", "rms_radial_arcsec"):
        # the bound is the loop holding through the bus (a loop that lost the field runs
        # to hundreds of arcsec), not the accuracy of a starved real-time run: on half a
        # core (three busy loops beside, this 2-core machine) it gave 3.3x the virtual-time
        # run's sigma, and beside a 2-job reproduce and the rest of the suite 6.7x (7.5
        # arcsec); a CAN run better than a third of the direct one would be suspect
        assert can[key] < 10.0 and can[key] / direct[key] > 0.33, key
    assert can["saturated_fraction"] == 0.0


def test_a_stabilised_field_on_the_fast_loop_fakes_no_steps(repo, tmp_path):
    """At 500 Hz the tracker's ticks are 2 ms and a stabilised field fires few events: a
    few quiet ticks are chance, not the stars gone silent after a step (judged on ticks,
    this run found a 5 px step at 1.14 s from 16 events)."""
    out = tmp_path / "run"
    sets = ["stage=flexure", "loop_hz=500", "window_ms=200", "dither_um=0.7", "dither_hz=5",
            "trajectory=square", "duration_s=2.5"]  # fmt: skip
    args = CLI + ["run", str(repo / "graphs/sim-closed-loop-v2.yaml"), "--seed", "2"]
    for s in sets:
        args += ["--set", s]
    result = subprocess.run(args + ["--out", str(out), "--quiet"], capture_output=True,
                            text=True, timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["tracker_jumps"] == 0
    assert m["sigma_x_arcsec"] < 3.0 and m["sigma_y_arcsec"] < 3.0
