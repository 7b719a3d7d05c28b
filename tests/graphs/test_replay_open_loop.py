"""graphs/replay-open-loop.yaml from the command line, on recordings of the simulator made by
graphs/sim-record-events.yaml, and on real recordings that are not star fields."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from event_fixtures import EVENTS as FIXTURES
from event_fixtures import need

CLI = [sys.executable, "-m", "ultrafine.tools.cli"]
DURATION = "duration_s=4"


def ultrafine(*args, ok=True):
    result = subprocess.run(CLI + list(args), capture_output=True, text=True, timeout=300)
    if ok:
        assert result.returncode == 0, result.stderr
    return result


def run(repo, graph, out, *sets):
    args = ["run", str(repo / "graphs" / graph), "--out", str(out), "--quiet"]
    for s in sets:
        args += ["--set", s]
    ultrafine(*args)
    with open(out / "trajectory.csv") as f:
        rows = list(csv.DictReader(f))
    return json.loads((out / "metrics.json").read_text()), rows


def record(repo, out, *sets):
    ultrafine(
        "run",
        str(repo / "graphs/sim-record-events.yaml"),
        "--out",
        str(out),
        "--quiet",
        *[a for s in (DURATION, *sets) for a in ("--set", s)],
    )
    return out / "events.raw", out / "truth.csv"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    repo = Path(__file__).resolve().parents[2]
    return record(repo, tmp_path_factory.mktemp("rec"))


def estimates(rows):
    return [(r["est_x_px"], r["est_y_px"]) for r in rows]


def test_the_replay_tracks_what_the_simulator_recorded(repo, tmp_path, recorded):
    events, truth = recorded
    direct, d_rows = run(
        repo, "sim-open-loop.yaml", tmp_path / "d", DURATION, "evaluation.truth_kind=total"
    )
    replay, r_rows = run(
        repo,
        "replay-open-loop.yaml",
        tmp_path / "r",
        f"events={events}",
        f"truth={truth}",
        "latency_ms=35",
        "window_ms=100",
    )
    # the same events reach both trackers (the replay's is perception v2, the simulator
    # graph's the paper's pipeline), each estimate stamped at its window's end less the
    # latency calibration, and both track to a couple of arcsec from the map origin on
    assert replay["events"] == direct["events"] and replay["tracked_fraction"] == 1.0
    assert len(r_rows) == replay["scored"] == len(d_rows) == 34
    assert [int(r["t_us"]) % 100_000 for r in r_rows] == [100_000 - 35_000] * 34
    assert replay["rmse_arcsec"] < 2.0 and direct["rmse_arcsec"] < 2.0


def test_a_clock_that_started_long_before_gives_the_same_track(repo, tmp_path, recorded):
    events, truth = recorded
    base, rows = run(
        repo, "replay-open-loop.yaml", tmp_path / "a", f"events={events}", f"truth={truth}"
    )
    ev2, tr2 = record(repo, tmp_path / "rec", "t_offset_us=1000000000")  # 1000 s: 59 loops
    late, late_rows = run(
        repo, "replay-open-loop.yaml", tmp_path / "b", f"events={ev2}", f"truth={tr2}"
    )
    assert late["source_t_offset_us"] == 1e9 and base["source_t_offset_us"] == 0
    assert estimates(late_rows) == estimates(rows)
    assert late["rmse_arcsec"] == pytest.approx(base["rmse_arcsec"], rel=1e-6)
    # trajectory.csv speaks the file's own time, as its truth CSV does
    assert [int(r["t_us"]) - 1_000_000_000 for r in late_rows] == [int(r["t_us"]) for r in rows]


def test_noisier_sensor_hot_pixels_and_fewer_stars(repo, tmp_path):
    events, truth = record(
        repo,
        tmp_path / "rec",
        "mag_limit=9.3",
        "hot_pixels=300",
        "leak_rate_hz=0.3",
        "trajectory=square",
        "seed=4",
    )
    m, rows = run(
        repo, "replay-open-loop.yaml", tmp_path / "r", f"events={events}", f"truth={truth}"
    )
    assert m["tracked_fraction"] > 0.95 and m["scored"] == len(rows) >= 30
    assert m["rmse_arcsec"] < 6.0  # no latency calibration: the square's corners cost most


def test_without_truth_it_still_writes_the_trajectory(repo, tmp_path, recorded):
    events, _ = recorded
    m, rows = run(repo, "replay-open-loop.yaml", tmp_path / "r", f"events={events}", "truth=")
    assert m["tracked_fraction"] == 1.0 and m["scored"] == 0 and "rmse_arcsec" not in m
    assert len(rows) > 300 and all(math.isnan(float(r["true_x_px"])) for r in rows)
    t = [int(r["t_us"]) for r in rows]
    assert set(np.diff(t)) == {10_000}  # every 10 ms window


@pytest.mark.parametrize("name", ["evt3_pedestrians_head.raw", "evt3_gen41_sample.raw"])
def test_a_recording_that_is_not_a_star_field_runs_to_its_end(repo, tmp_path, name):
    m, rows = run(
        repo,
        "replay-open-loop.yaml",
        tmp_path / "r",
        f"events={need(FIXTURES / name)}",
        "window_ms=5",
        "skip_s=0",
    )
    assert m["events"] > 0 and m["batches"] >= 1 and "rmse_arcsec" not in m
    assert m["source_t_offset_us"] > 5e6  # the sensor's own clock, played from 0
    run_json = json.loads((tmp_path / "r" / "run.json").read_text())
    assert run_json["graph_time_s"] < 0.1  # it stopped at the end of the file


def test_bad_paths_are_graph_errors_naming_the_file(repo, tmp_path):
    graph = str(repo / "graphs/replay-open-loop.yaml")
    bad = ultrafine("check", graph, ok=False)  # events not given: caught before anything runs
    assert bad.returncode == 2, bad.stderr
    line = 1 + (repo / "graphs/replay-open-loop.yaml").read_text().splitlines().index(
        next(x for x in (repo / "graphs/replay-open-loop.yaml").read_text().splitlines()
             if x.strip().startswith("events:"))
    )  # fmt: skip
    assert f"replay-open-loop.yaml:{line}: var 'events' must be given" in bad.stderr
    assert "--set events=VALUE" in bad.stderr and bad.stderr.count("\n") == 2  # and a total
    bad = ultrafine("check", graph, "--set", f"events={tmp_path / 'none.raw'}", ok=False)
    assert bad.returncode == 2 and "none.raw: cannot open" in bad.stderr
    (tmp_path / "t.csv").write_text("time,x,y\n")
    (tmp_path / "e.raw").write_bytes(
        (FIXTURES / "evt3_pedestrians_head.raw").read_bytes()
        if (FIXTURES / "evt3_pedestrians_head.raw").exists()
        else b"% evt 3.0\n"
    )
    bad = ultrafine(
        "run",
        graph,
        "--set",
        f"events={tmp_path / 'e.raw'}",
        "--set",
        f"truth={tmp_path / 't.csv'}",
        ok=False,
    )
    assert bad.returncode == 2 and "t.csv at byte 0: line 1: header 'time,x,y' lacks" in bad.stderr
    assert "Traceback" not in bad.stderr
