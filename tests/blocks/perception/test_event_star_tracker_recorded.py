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
    assert s["steps"] == 1 and s["tracked_fraction"] == 1.0
    assert metrics["tracker_jumps"] == 1
    # the dark pixels the stars left fire OFF events for hundreds of ms: voted on, they put
    # the field back where it was 0.3 s after the step (RMSE 1.36 px then)
    assert s["rmse_px"] < 0.8 and s["step_error_100ms_px"] < 1.0
    # the step's own events, taken in for a tick before it was found, pulled the velocity
    # to 6 px/s (a hold's is under 1): kept, it carried the estimate off; the filter
    # restarts at the velocity it had before
    settling = [v for t, v in speeds if 1.50e6 <= t <= 1.80e6]  # the step is at 1.48 s
    assert settling and max(settling) < 2.0
