"""The monitor's snapshot builder on hand-made messages: ellipse, error series, banner rules."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ultrafine.blocks.messages.perception import (
    EventFrame,
    FilterState,
    StarList,
    TrackerMap,
    TranslationEstimate,
)
from ultrafine.blocks.messages.stage import StageCommand, StageState
from ultrafine.blocks.monitor.banner import banner, status_flags
from ultrafine.blocks.monitor.error_stats import ellipse_3sigma, thin
from ultrafine.blocks.monitor.snapshot import MonitorInputs, ViewSettings, build_snapshot
from ultrafine.drivers.stage_models import (
    STATUS_FAULT,
    STATUS_HOLD,
    STATUS_LIMIT_X,
    STATUS_RECENTRE,
)

IFOV = 4.219


def states(xy_px, t0_us=0, dt_us=100_000, valid=True):
    return [
        FilterState(
            t_us=t0_us + k * dt_us,
            t_end_us=t0_us + k * dt_us,
            valid=valid,
            x_px=float(x),
            y_px=float(y),
            state="tracking",
        )
        for k, (x, y) in enumerate(xy_px)
    ]


def frame(t_end_us, n):
    x = np.arange(n, dtype=np.uint16)
    return EventFrame(
        t_us=t_end_us,
        t_start_us=t_end_us - 100_000,
        t_end_us=t_end_us,
        x=x,
        y=x,
        count=np.full(n, 2, np.uint32),
        on_count=np.ones(n, np.uint32),
        t_mean_us=np.zeros(n),
    )


def test_the_3_sigma_ellipse_has_the_axes_and_angle_of_the_covariance():
    rng = np.random.default_rng(1)
    a, b, angle = 2.0, 0.5, math.radians(30)
    pts = rng.normal(size=(20000, 2)) * [a, b]
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    pts = pts @ rot.T + [1.0, -2.0]
    e = ellipse_3sigma(pts[:, 0], pts[:, 1])
    assert e["a_arcsec"] == pytest.approx(3 * a, rel=0.03)
    assert e["b_arcsec"] == pytest.approx(3 * b, rel=0.03)
    assert math.tan(e["angle_rad"]) == pytest.approx(math.tan(angle), rel=0.05)
    assert (e["cx_arcsec"], e["cy_arcsec"]) == pytest.approx((1.0, -2.0), abs=0.05)
    assert e["n"] == 20000
    assert ellipse_3sigma(np.zeros(2), np.zeros(2)) is None  # too few points


def test_thin_keeps_at_most_max_points_and_the_newest():
    items = list(range(1000))
    kept = thin(items, 100)
    assert len(kept) <= 100 and kept[-1] == 999
    assert thin(items[:50], 100) == items[:50]


def test_the_error_series_is_in_arcsec_valid_estimates_only_and_thinned():
    xy = [(k * 0.01, -k * 0.02) for k in range(2000)]
    s = states(xy, dt_us=1000) + states([(99.0, 99.0)], t0_us=2_000_000, valid=False)
    snap = build_snapshot(
        MonitorInputs(now_us=2_000_000, states=s), ViewSettings(max_points=500), seq=1
    )
    err = snap["error"]
    assert len(err["t_s"]) <= 500 and err["t_s"][-1] == pytest.approx(1.999)
    assert err["x_arcsec"][-1] == pytest.approx(19.99 * IFOV, abs=1e-3)
    assert err["r_arcsec"][-1] == pytest.approx(math.hypot(19.99, 39.98) * IFOV, abs=1e-3)
    assert err["ellipse"]["n"] == 2000  # the ellipse is of every estimate, not the thinned
    assert err["limit_arcsec"] == 10.0
    assert 0 < err["within_limit"] < 1
    assert snap["health"]["loop_hz"] == pytest.approx(2000 / 2.0, rel=0.01)


def test_health_frame_and_overlays_match_by_window():
    raw, clean = frame(500_000, 400), frame(500_000, 100)
    stars = StarList(
        t_us=500_000,
        t_end_us=500_000,
        x_px=np.array([10.0, 20.5]),
        y_px=np.array([5.0, np.nan]),
        weight=np.ones(2),
    )
    tmap = TrackerMap(
        t_us=500_000,
        t_end_us=500_000,
        x_px=np.array([10.1]),
        y_px=np.array([5.1]),
        match_x_px=np.array([10.0]),
        match_y_px=np.array([5.0]),
    )
    est = TranslationEstimate(t_us=450_000, valid=True, state="tracking", inliers=7, map_stars=9)
    snap = build_snapshot(
        MonitorInputs(
            now_us=500_000, frame=raw, clean=clean, stars=stars, tracker_map=tmap, estimate=est
        ),
        ViewSettings(),
        seq=3,
    )
    f, h = snap["frame"], snap["health"]
    assert f["key"] == 500_000 and f["events"] == 800
    assert f["stars"] == [[10.0, 5.0], [20.5, None]]  # NaN is null in JSON
    assert f["map"] == [[10.1, 5.1]] and f["matches"] == [[10.0, 5.0]]
    assert h["event_rate_hz"] == pytest.approx(800 / 0.1)
    assert h["noise_share"] == pytest.approx(0.75)
    assert (h["stars_detected"], h["stars_tracked"], h["map_stars"]) == (2, 7, 9)
    assert h["tracker_state"] == "tracking"
    json.dumps(snap, allow_nan=False)  # strict JSON
    other = build_snapshot(
        MonitorInputs(now_us=600_000, frame=raw, clean=frame(600_000, 1)), ViewSettings(), seq=4
    )
    assert other["health"]["noise_share"] is None  # different windows: not compared


def test_stage_series_flags_and_block_rows():
    cmds = [StageCommand(t_us=k * 100_000, x_um=k, y_um=-k) for k in range(5)]
    st = [
        StageState(t_us=k * 1000, x_um=k / 10, y_um=0.0, status=STATUS_LIMIT_X | STATUS_HOLD)
        for k in range(500)
    ]
    before = {"blocks": {"pid": {"calls": 10, "busy_s": 0.001}}}
    now = {
        "clock": "realtime",
        "links": {},
        "blocks": {
            "pid": {
                "calls": 30,
                "busy_s": 0.005,
                "p99_ms": 0.3,
                "max_ms": 0.9,
                "cycle_slips": 2,
                "blocked": 0,
            }
        },
    }
    snap = build_snapshot(
        MonitorInputs(now_us=500_000, commands=cmds, stage=st, runtime=now, runtime_before=before),
        ViewSettings(max_points=100),
        seq=1,
    )
    s = snap["stage"]
    assert s["cmd_x_um"] == [0, 1, 2, 3, 4] and len(s["x_um"]) <= 100
    assert s["x_um"][-1] == pytest.approx(49.9)
    assert s["flags"] == ["limit x", "hold"]
    pid = snap["blocks"]["pid"]
    assert pid["mean_ms"] == pytest.approx(0.2)  # 4 ms over 20 calls since the last view
    assert pid["cycle_slips"] == 2
    assert snap["links"] == "n/a" and snap["clock"] == "realtime"
    assert build_snapshot(MonitorInputs(now_us=0), ViewSettings(), seq=1)["blocks"] is None


def test_banner_rules():
    ok_est = TranslationEstimate(t_us=0, valid=True, state="tracking")
    ok_state = FilterState(t_us=0, t_end_us=900_000, valid=True, state="tracking")
    ok_stage = StageState(t_us=990_000, status=1)
    assert banner(1_000_000, ok_est, ok_state, ok_stage) == []
    assert banner(1_000_000, None, None, None) == []  # nothing heard of yet: no alarm
    acquiring = TranslationEstimate(state="acquiring")
    invalid = FilterState(t_end_us=900_000, valid=False)
    assert banner(1_000_000, acquiring, invalid, None) == []  # not yet a hold

    def texts(*args, **kw):
        return [line["text"] for line in banner(1_000_000, *args, **kw)]

    lost = TranslationEstimate(state="lost")
    assert texts(lost, invalid, None) == [
        "tracker LOST: no stars matched",
        "PID HOLD: no valid estimate, last target held",
    ]
    limit = StageState(t_us=990_000, status=STATUS_LIMIT_X | STATUS_HOLD)
    assert texts(ok_est, ok_state, limit) == ["stage at its travel limit (x) and held there"]
    fault = StageState(t_us=990_000, status=STATUS_FAULT)
    assert banner(1_000_000, ok_est, ok_state, fault)[0]["level"] == "fault"
    assert "stage FAULT" in texts(ok_est, ok_state, fault)[0]
    held = StageState(t_us=990_000, status=STATUS_HOLD)
    assert banner(1_000_000, ok_est, ok_state, held) == [
        {"level": "hold", "text": "stage HOLD: set-point held"}
    ]
    silent = StageState(t_us=0)
    assert texts(ok_est, ok_state, silent, stale_ms=500) == ["no stage state for 1000 ms"]
    old = FilterState(t_end_us=0, valid=True)
    assert texts(ok_est, old, ok_stage, stale_ms=500) == ["no estimate for 1000 ms"]
    assert status_flags(STATUS_FAULT | 1) == ["moving", "fault"]
    assert status_flags(STATUS_HOLD | 64) == ["hold", "0x40"]
    recentre = StageState(t_us=990_000, status=STATUS_LIMIT_X | STATUS_HOLD | STATUS_RECENTRE)
    assert texts(ok_est, ok_state, recentre) == [
        "stage at its travel limit (x) and held there",
        "stage asks for a re-centre (attitude offload)",
    ]  # a bit the monitor cannot name


def test_health_shows_the_loops_self_assessment():
    from ultrafine.blocks.messages.pointing import PointingAssessment

    a = PointingAssessment(t_us=5_000_000, span_s=10.0, sigma_x_self_arcsec=0.61,
                           sigma_y_self_arcsec=0.58)  # fmt: skip
    snap = build_snapshot(MonitorInputs(now_us=5_000_000, assessment=a), ViewSettings(), seq=1)
    assert snap["health"]["sigma_self_arcsec"] == [0.61, 0.58]
    assert snap["health"]["self_span_s"] == 10.0
    bare = build_snapshot(MonitorInputs(now_us=5_000_000), ViewSettings(), seq=2)
    assert bare["health"]["sigma_self_arcsec"] is None
    json.dumps(snap)
