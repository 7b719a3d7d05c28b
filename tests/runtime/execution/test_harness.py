"""The one-block harness."""

from __future__ import annotations

import pytest

from ultrafine.blocks.signals.arithmetic import Difference, Gain
from ultrafine.blocks.signals.sources import SineSource, StepSource
from ultrafine.blocks.signals.statistics import SignalStats
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.messages import Scalar
from ultrafine.runtime.params import ParamError


def test_feed_and_capture():
    h = BlockHarness(Gain, {"k": 2.0})
    h.feed("inp", Scalar(t_us=10, value=1.5))
    assert h.outputs["out"] == [Scalar(t_us=10, value=3.0)]
    assert h.now_us == 10


def test_sampled_input_is_used_by_the_handler():
    h = BlockHarness(Difference)
    h.feed("reference", Scalar(t_us=0, value=5.0))
    assert h.outputs["out"] == []  # the reference has no handler: it is only sampled
    h.feed("measurement", Scalar(t_us=5, value=1.0))
    assert h.outputs["out"][-1].value == 4.0


def test_timers_at_nominal_ticks():
    h = BlockHarness(StepSource, {"rate_hz": 10, "step_s": 0.25, "after": 2.0})
    h.run_timers(until_us=500_000)
    assert [m.t_us for m in h.outputs["out"]] == [0, 100_000, 200_000, 300_000, 400_000]
    assert [m.value for m in h.outputs["out"]] == [0.0, 0.0, 0.0, 2.0, 2.0]


def test_seeded_rng_matches_between_harness_runs():
    def values(seed):
        h = BlockHarness(SineSource, {"amplitude": 0.0, "noise_std": 1.0}, seed=seed)
        h.run_timers(until_us=100_000)
        return [m.value for m in h.outputs["out"]]

    assert values(1) == values(1) and values(1) != values(2)


def test_metrics_and_stop():
    h = BlockHarness(SignalStats, {"prefix": "x"})
    for i in range(4):
        h.feed("inp", Scalar(t_us=i, value=float(i)))
    h.stop()
    assert h.metrics["x_count"] == 4 and h.metrics["x_mean"] == 1.5


def test_bad_params_and_time_going_back():
    with pytest.raises(ParamError, match="below the minimum"):
        BlockHarness(SineSource, {"freq_hz": -1.0})
    h = BlockHarness(Gain)
    h.feed("inp", Scalar(t_us=100, value=1.0))
    with pytest.raises(ValueError, match="cannot go back"):
        h.feed("inp", Scalar(t_us=50, value=1.0))
