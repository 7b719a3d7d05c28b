"""The event star tracker on a simulated recording of its own (the `steps` family), replayed
as the replay graph plays it: what synthetic events cannot show (lagging dark pixels)."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.perception import event_kernels as k
from ultrafine.drivers.eventfiles.truth_csv import read_truth_csv
from ultrafine.tools.bench_replay import packets
from ultrafine.tools.perception_chain import ReplayChain
from ultrafine.tools.replay_scores import SKIP_S, score
from ultrafine.tools.scenarios import record


@pytest.fixture(scope="module")
def steps_recording(tmp_path_factory):
    """3 s of steps-s1: one step of 9 px at 1.48 s, then a hold."""
    return record("steps", 1, tmp_path_factory.mktemp("steps"), duration_s=3.0)


def test_a_step_is_followed_and_the_pixels_it_left_do_not_pull_it_back(steps_recording):
    chain = ReplayChain(10.0, {"origin_after_s": SKIP_S})
    played, estimates, speeds = packets(str(steps_recording / "events.raw"), 10.0), [], []
    while True:
        try:
            estimates.append(chain.window(next(played)))
            kf = chain.tracker.block.core.kf
            speeds.append((estimates[-1][0], float(np.hypot(kf[k.VX], kf[k.VY]))))
        except StopIteration as end:
            t_origin = end.value
            break
    metrics = chain.stop()
    s = score(estimates, read_truth_csv(steps_recording / "truth.csv"), t_origin)
    # every window but the first scored one, where the map's origin is taken (the filter
    # starts at the origin's time, and is where the field is only from the next tick on)
    assert s["steps"] == 1 and s["tracked_fraction"] >= 1 - 1.5 / len(estimates)
    assert metrics["tracker_jumps"] == 1
    # the dark pixels the stars left fire OFF events for hundreds of ms: voted on, they put
    # the field back where it was 0.3 s after the step (RMSE 1.36 px then)
    assert s["rmse_px"] < 0.8 and s["step_error_100ms_px"] < 1.0
    # the step's own events, taken in for a tick before it was found, pulled the velocity
    # to 6 px/s (a hold's is under 1): kept, it carried the estimate off; the filter
    # restarts at the velocity it had before
    settling = [v for t, v in speeds if 1.50e6 <= t <= 1.80e6]  # the step is at 1.48 s
    assert settling and max(settling) < 2.0


PX_ARCSEC = 4.219


@pytest.fixture(scope="module")
def sway_recording(tmp_path_factory):
    """2 s of a fast sway: 3 Hz of 12 / 6 px and 7.5 Hz of 2 / 4 px (up to 300 px/s)."""
    from importlib import resources

    from ultrafine.runtime.execution.runner import run_graph
    from ultrafine.runtime.loading.loader import load_graph

    sways = [{"kind": "sine", "freq_hz": 3.0, "amplitude_x_arcsec": 12 * PX_ARCSEC,
              "amplitude_y_arcsec": 6 * PX_ARCSEC, "phase_y_deg": 40.0},
             {"kind": "sine", "freq_hz": 7.5, "amplitude_x_arcsec": 2 * PX_ARCSEC,
              "amplitude_y_arcsec": 4 * PX_ARCSEC}]  # fmt: skip
    sets = {"trajectory": "none", "noise": 1e-9, "pointing.components": sways, "seed": 7,
            "duration_s": 2.0}  # fmt: skip
    graph = load_graph(str(resources.files("ultrafine.graphs") / "sim-record-events.yaml"), sets)
    folder = tmp_path_factory.mktemp("sway")
    assert run_graph(graph, folder, quiet=True).exit_code == 0
    return folder


def test_a_fast_sway_is_followed_through_the_steps_its_lag_looks_like(sway_recording):
    chain = ReplayChain(10.0, {"origin_after_s": SKIP_S})
    played, estimates = packets(str(sway_recording / "events.raw"), 10.0), []
    while True:
        try:
            estimates.append(chain.window(next(played)))
        except StopIteration as end:
            t_origin = end.value
            break
    s = score(estimates, read_truth_csv(sway_recording / "truth.csv"), t_origin)
    # the filter lags the swings by pixels and a vote takes the lag for a step (0.84 s):
    # held at its velocity from before, the filter lost the field for good (RMSE 45 px
    # over these 2 s, 114 px over 12); the events show it moving on, and it follows, a
    # few px behind at the swings' turns (3.9 px)
    assert s["tracked_fraction"] >= 1 - 1.5 / len(estimates) and s["rmse_px"] < 8.0
