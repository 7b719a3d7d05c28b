"""The event camera simulator, one block at a time, on hand-made star fields."""

from __future__ import annotations

import numpy as np
import pytest
from sky import DEC0, RA0, write_field

from ultrafine.blocks.messages.stage import StageState
from ultrafine.blocks.sim.event_camera import EventCameraSim
from ultrafine.blocks.sim.pointing_disturbance import PointingDisturbance
from ultrafine.runtime.execution.harness import BlockHarness

QUIET = {"leak_rate_hz": 0.0, "shot_rate_hz": 0.0, "hot_pixels": 0}


def camera(tmp_path, stars, seed=0, **params):
    cat = write_field(tmp_path / "tyc2.dat", stars)
    p = {
        "catalog": str(cat),
        "ra_deg": RA0,
        "dec_deg": DEC0,
        "epoch_yr": 2000.0,
        "packet_hz": 100.0,
        **params,
    }
    return BlockHarness(EventCameraSim, p, seed=seed)


def run(cam, until_us, drift=None, stage=()):
    """Tick the camera up to until_us, feeding drift and stage messages in time order."""
    period = int(1e6 / cam.block.packet_hz)
    stage = sorted(stage, key=lambda m: m.t_us)
    for t in range(0, until_us + 1, period):
        if drift is not None:
            while drift.now_us <= t:
                before = len(drift.outputs["drift"])
                drift.run_timers(until_us=drift.now_us + period)
                for msg in drift.outputs["drift"][before:]:
                    cam.feed("drift", msg, at_us=max(cam.now_us, msg.t_us))
        while stage and stage[0].t_us <= t:
            cam.feed("stage", stage.pop(0), at_us=max(cam.now_us, stage[0].t_us) if stage else None)
        cam.tick(at_us=t)
    cam.stop()
    events = [p.events for p in cam.outputs["events"]]
    return np.concatenate(events) if events else np.zeros(0)


def near(ev, x, y, r=6.0):
    return ev[(np.abs(ev["x"] - x) <= r) & (np.abs(ev["y"] - y) <= r)]


def test_a_still_sky_makes_no_star_events(tmp_path):
    cam = camera(tmp_path, [(0, 0, 6.0), (100, 50, 8.0)], **QUIET)
    ev = run(cam, 300_000)
    assert ev.size == 0
    assert cam.metrics["stars_in_view"] == 2


def test_a_stage_move_shows_when_the_stage_reports_it_not_before(tmp_path):
    cam = camera(tmp_path, [(0.0, 0.0, 6.0)], **QUIET)
    ev = run(cam, 400_000, stage=[StageState(t_us=200_000, x_um=20.0, y_um=-24.3)])
    assert ev.size > 0 and ev["t"].min() >= 200_000
    truth = cam.outputs["truth"][-1]
    assert truth.x_px[-1] == pytest.approx(-20.0 / 4.86) and truth.y_px[-1] == pytest.approx(5.0)
    assert truth.stage_x_um[-1] == 20.0


def drifting_events(tmp_path, stage_um, seed=0):
    """Events of three stars on the linear drift, with the stage held at stage_um."""
    stars = [(0.0, 0.0, 6.0), (-300.3, 120.7, 6.5), (250.6, -200.2, 7.0)]
    cam = camera(tmp_path, stars, seed=seed, contrast_sigma=0.0, **QUIET)
    drift = BlockHarness(PointingDisturbance, {"trajectory": "linear"})
    stage = [StageState(t_us=0, x_um=stage_um[0], y_um=stage_um[1])]
    return run(cam, 1_500_000, drift=drift, stage=stage)


def test_stage_displacement_of_whole_pixels_shifts_every_event_exactly(tmp_path):
    base = drifting_events(tmp_path, (0.0, 0.0))
    moved = drifting_events(tmp_path, (3 * 4.86, -2 * 4.86))  # +3 px, -2 px of stage travel
    assert base.size > 1000 and moved.size == base.size
    assert np.array_equal(moved["x"].astype(int), base["x"].astype(int) - 3)
    assert np.array_equal(moved["y"].astype(int), base["y"].astype(int) + 2)
    assert np.array_equal(moved["t"], base["t"]) and np.array_equal(moved["p"], base["p"])


def test_stage_displacement_moves_every_centroid_by_minus_d_over_pitch(tmp_path):
    d = (10.0, 6.3)
    base, moved = drifting_events(tmp_path, (0.0, 0.0)), drifting_events(tmp_path, d)
    for x0, y0 in ((639.5, 359.5), (339.2, 480.2), (890.1, 159.3)):
        b, m = near(base, x0, y0, 12), near(moved, x0 - d[0] / 4.86, y0 - d[1] / 4.86, 12)
        assert m["x"].mean() - b["x"].mean() == pytest.approx(-d[0] / 4.86, abs=0.05)
        assert m["y"].mean() - b["y"].mean() == pytest.approx(-d[1] / 4.86, abs=0.05)


def test_faint_stars_give_fewer_and_later_events(tmp_path):
    cam = camera(tmp_path, [(-200, 0, 5.0), (200, 0, 9.5)], **QUIET)
    ev = run(cam, 400_000, stage=[StageState(t_us=100_000, x_um=15.0, y_um=0.0)])
    bright = near(ev, 639.5 - 200 - 15 / 4.86 / 2, 359.5, 8)
    faint = near(ev, 639.5 + 200 - 15 / 4.86 / 2, 359.5, 8)
    assert bright.size > 2 * faint.size > 0
    fifth = lambda e: np.sort(e["t"])[4] - 100_000  # noqa: E731  latency of the 5th event
    assert fifth(faint) > 3 * fifth(bright)


def test_moving_star_balances_on_and_off_events(tmp_path):
    cam = camera(tmp_path, [(0, 0, 6.0)], **QUIET)
    drift = BlockHarness(PointingDisturbance, {"trajectory": "linear"})
    ev = run(cam, 3_000_000, drift=drift)  # 18 arcsec/s for 3 s: about 13 px
    on, off = int((ev["p"] == 1).sum()), int((ev["p"] == 0).sum())
    assert on > 500 and abs(on - off) / (on + off) < 0.1


def test_noise_rates_match_the_configured_ones(tmp_path):
    params = {
        "width_px": 256,
        "height_px": 128,
        "mag_limit": -5.0,
        "leak_rate_hz": 1.0,
        "shot_rate_hz": 2.0,
        "hot_pixels": 5,
        "hot_rate_hz": 500.0,
    }
    cam = camera(tmp_path, [(0, 0, 6.0)], **params)
    ev = run(cam, 2_000_000)
    seconds = 2.0
    expected = 256 * 128 * 3.0 + 5 * 500.0
    assert ev.size / seconds == pytest.approx(expected, rel=0.02)
    assert cam.metrics["noise_event_rate_hz"] == pytest.approx(expected, rel=0.02)
    on_share = (256 * 128 * (1.0 + 1.0) + 5 * 250.0) / expected
    assert (ev["p"] == 1).mean() == pytest.approx(on_share, abs=0.01)
    per_pixel = np.bincount(ev["y"].astype(np.int64) * 256 + ev["x"], minlength=256 * 128)
    assert (per_pixel > 400).sum() == 5  # the hot pixels, about 1000 events each
    assert np.all(np.diff(ev["t"]) >= 0)


def test_same_seed_same_events(tmp_path):
    stars = [(0, 0, 6.0), (50, 20, 8.0)]
    params = {"shot_rate_hz": 1.0}
    runs = []
    for seed in (4, 4, 5):
        cam = camera(tmp_path, stars, seed=seed, **params)
        runs.append(
            run(
                cam,
                500_000,
                drift=BlockHarness(
                    PointingDisturbance, {"trajectory": "circle", "noise": 1e-8}, seed=seed
                ),
            )
        )
    assert runs[0].tobytes() == runs[1].tobytes()
    assert runs[0].tobytes() != runs[2].tobytes()


def test_screen_refresh_mode_fires_after_each_refresh(tmp_path):
    fast = {"tau_bright_us": 20.0, "tau_max_us": 100.0, **QUIET}  # pixels settle in 0.1 ms

    def share_early(**extra):
        cam = camera(tmp_path, [(0, 0, 5.0)], **fast, **extra)
        ev = run(cam, 1_000_000, drift=BlockHarness(PointingDisturbance, {"trajectory": "square"}))
        assert ev.size > 100
        # refreshes fall on the nearest whole us; allow the rounding
        return np.mean(np.mod(ev["t"] + 1, 1e6 / 120) < 1000)

    assert share_early(screen_refresh_hz=120.0) > 0.9  # events follow each refresh
    assert share_early() < 0.3  # a continuous scene: spread over the frame (1/8.3 expected)


def test_sparse_field_warns_with_count_and_magnitude(tmp_path):
    cam = camera(tmp_path, [(0, 0, 6.0), (40, 40, 10.5), (-40, 30, 11.0)], mag_limit=10.0)
    (warning,) = cam.context.warnings
    assert "only 1 stars in view with mag <= 10" in warning
    assert "a magnitude limit of 11.0 would give 3" in warning


def test_the_truth_keeps_its_sampling_when_the_pixels_step_finer(tmp_path):
    """The pixels step every pixel_step_us, the truth is sampled every step_us."""
    for pixel_step_us in (250, 1000):
        cam = camera(tmp_path, [(0, 0, 6.0)], pixel_step_us=pixel_step_us, **QUIET)
        run(cam, 50_000)
        times = np.concatenate([m.times_us for m in cam.outputs["truth"]])
        assert np.all(times % 1000 == 0) and np.all(np.diff(times) == 1000)
