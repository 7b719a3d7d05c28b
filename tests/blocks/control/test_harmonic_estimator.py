"""Learning reaction-wheel harmonics from events and cancelling them by feed-forward."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from ultrafine.blocks.control.harmonic_estimator import HarmonicEstimator
from ultrafine.blocks.control.pid import PointingPid
from ultrafine.blocks.messages.events import EVENT_DTYPE, EventPacket
from ultrafine.blocks.messages.harmonics import HarmonicModel, WheelSpeeds
from ultrafine.blocks.messages.perception import FilterState, StarList
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.params import ParamError

IFOV_ARCSEC = 4.219


def model(cos_x=0.0, sin_x=0.0, cos_y=0.0, sin_y=0.0, f=47.0):
    return HarmonicModel(
        t_us=0,
        freqs_hz=np.array([f]),
        cos_x_px=np.array([cos_x]),
        sin_x_px=np.array([sin_x]),
        cos_y_px=np.array([cos_y]),
        sin_y_px=np.array([sin_y]),
    )


def test_a_model_gives_position_and_velocity_of_its_sinusoids():
    m = model(cos_x=1.0, sin_y=2.0, f=10.0)
    w = 2 * math.pi * 10.0
    x, y, vx, vy = m.at(0.01)
    assert x == pytest.approx(math.cos(w * 0.01)) and y == pytest.approx(2 * math.sin(w * 0.01))
    assert vx == pytest.approx(-w * math.sin(w * 0.01))
    assert vy == pytest.approx(2 * w * math.cos(w * 0.01))
    assert HarmonicModel(t_us=0).at(1.0) == (0.0, 0.0, 0.0, 0.0)


def test_the_pid_sends_the_harmonics_ahead_by_the_stage_lead():
    h = BlockHarness(PointingPid, {"kp": 1.0, "feedforward_lead_ms": 2.0})
    h.feed("harmonics", model(sin_x=1.0))
    h.feed("estimate", FilterState(t_us=100_000, valid=True), at_us=100_000)
    cmd = h.outputs["command"][-1]
    phase = 2 * math.pi * 47.0 * 0.102
    assert cmd.x_um == pytest.approx(4.86 * math.sin(phase))  # the stage follows the image
    assert cmd.vx_um_s == pytest.approx(4.86 * 2 * math.pi * 47.0 * math.cos(phase))


def test_between_estimates_the_target_is_resent_at_command_hz_and_not_at_zero():
    fast = BlockHarness(PointingPid, {"kp": 1.0, "command_hz": 1000.0, "feedforward_lead_ms": 2.0})
    fast.feed("harmonics", model(sin_x=1.0))
    fast.feed("estimate", FilterState(t_us=0, valid=True, vx_px_s=1.0), at_us=0)
    fast.run_timers(10_000)
    cmds = fast.outputs["command"]
    assert len(cmds) == 11  # the estimate's, then one per ms
    assert [c.t_us for c in cmds[1:]] == list(range(0, 10_000, 1000))
    c = cmds[-1]  # the ramp (1 px/s) has moved on 9 ms, plus the harmonic then
    expect = 4.86 * 0.009 + 4.86 * math.sin(2 * math.pi * 47.0 * 0.011)
    assert c.x_um == pytest.approx(expect)
    off = BlockHarness(PointingPid, {"kp": 1.0})
    off.feed("estimate", FilterState(t_us=0, valid=True), at_us=0)
    off.run_timers(10_000)
    assert len(off.outputs["command"]) == 1  # command_hz 0: the timer is off


def test_frequencies_must_be_positive():
    with pytest.raises(ParamError, match="freqs_hz"):
        BlockHarness(HarmonicEstimator, {"freqs_hz": [47.0, -1.0]})


def test_events_near_stars_are_fitted_once_per_block():
    """Signed event offsets that swing with the disturbance move the model along it."""
    h = BlockHarness(
        HarmonicEstimator,
        {
            "freqs_hz": [47.0],
            "block_ms": 100.0,
            "gain": 1.0,
            "sense_gain": 1.0,
            "sense_phase_deg": 0.0,
            "min_events": 10,
        },
    )
    h.feed("stars", StarList(t_us=0, x_px=np.array([100.0]), y_px=np.array([50.0])))
    rng = np.random.default_rng(1)
    for k in range(60):  # 2 ms packets: ON events ahead of x = 0.4 sin(wt), OFF behind
        t = rng.uniform(k * 2000, (k + 1) * 2000, 40).astype(np.int64)
        t.sort()
        ev = np.zeros(40, EVENT_DTYPE)
        ev["t"], ev["p"], ev["y"] = t, np.arange(40) % 2, 50
        swing = 0.4 * np.sin(2 * np.pi * 47.0 * t / 1e6)
        jump = rng.random(40) < np.abs(swing)  # a +-1 px offset this often: mean = swing
        side = np.where(ev["p"] == 1, 1, -1) * np.sign(swing)
        ev["x"] = 100 + np.where(jump, side, 0)
        h.feed(
            "events",
            EventPacket(
                t_us=(k + 1) * 2000, t_start_us=k * 2000, t_end_us=(k + 1) * 2000, events=ev
            ),
            at_us=(k + 1) * 2000,
        )
    assert len(h.outputs["model"]) == 1  # the first 100 ms block; the second not yet ended
    m = h.outputs["model"][0]
    assert m.sin_x_px[0] == pytest.approx(0.4, abs=0.1) and abs(m.cos_x_px[0]) < 0.1
    assert abs(m.sin_y_px[0]) < 0.05 and m.updates == 1


def test_the_realistic_graph_learns_a_wheel_harmonic_and_cancels_it(repo, tmp_path):
    """47 Hz at 2 arcsec per axis, ten times the loop's reach: learnt from the simulated
    events to within a fifth of its amplitude and 30 degrees of its phase, and cancelled."""
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "ultrafine.tools.cli",
        "run",
        str(repo / "graphs" / "sim-closed-loop-realistic.yaml"),
        "--set",
        "duration_s=4",
        "--set",
        "wheel_83_arcsec=0",
        "--set",
        "wheel_118_arcsec=0",
        "--set",
        "harmonics.freqs_hz=[47.0]",
        "--out",
        str(out),
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    m = json.loads((out / "metrics.json").read_text())
    assert m["harmonics_47hz_x_px"] == pytest.approx(2.0 / IFOV_ARCSEC, rel=0.2)
    assert m["harmonics_47hz_y_px"] == pytest.approx(2.0 / IFOV_ARCSEC, rel=0.2)
    assert abs(m["harmonics_47hz_x_deg"] - 0.0) < 30  # the graph's phase_x_deg
    assert abs(m["harmonics_47hz_y_deg"] - 90.0) < 30  # its phase_y_deg
    # uncancelled the harmonic alone would leave 2 / sqrt(2) = 1.41 arcsec per axis
    assert m["sigma_x_arcsec"] < 1.1 and m["sigma_y_arcsec"] < 1.1


def test_a_wheel_speed_report_carries_each_harmonic_over_continuously():
    """From the ADCS's new speeds the model goes on from where it was: the same motion at
    the report's time, the new frequency after it."""
    h = BlockHarness(HarmonicEstimator, {"freqs_hz": [47.0, 83.0], "block_ms": 100.0})
    h.block.h[:] = [[0.3 + 0.1j, -0.2j], [0.05, 0.4 - 0.3j]]  # as learnt so far (px)

    def motion(freqs, t_s):
        w = 2 * np.pi * np.asarray(freqs)
        return (h.block.h * np.exp(1j * w * t_s)).real.sum(axis=1)

    t0 = 123.456
    before = motion([47.0, 83.0], t0)
    h.feed("speeds", WheelSpeeds(t_us=int(t0 * 1e6), freqs_hz=np.array([47.5, 82.0])))
    assert np.allclose(motion([47.5, 82.0], t0), before, atol=1e-9)
    h.feed("speeds", WheelSpeeds(t_us=int(t0 * 1e6) + 1, freqs_hz=np.array([47.5])))
    assert np.allclose(h.block.w / (2 * np.pi), [47.5, 82.0])  # a report of the wrong size
    h.stop()
    assert h.metrics["block_bad_speeds"] == 1
    fixed = BlockHarness(HarmonicEstimator, {"freqs_hz": [47.0], "follow_speeds": False})
    fixed.feed("speeds", WheelSpeeds(t_us=1_000, freqs_hz=np.array([50.0])))
    assert np.allclose(fixed.block.w / (2 * np.pi), [47.0])
