"""The tracker on hand-made star lists: acquisition, tracking, jumps, loss, map upkeep."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.messages.perception import StarList
from ultrafine.blocks.perception.star_tracker import StarTracker
from ultrafine.runtime.execution.harness import BlockHarness

RNG = np.random.default_rng(0)
SKY = np.column_stack([RNG.uniform(100, 1180, 12), RNG.uniform(80, 640, 12)])


def stars(k, t=(0.0, 0.0), which=None, extra=None, noise=0.02, window_us=100_000):
    pos = SKY if which is None else SKY[which]
    pos = pos + np.asarray(t) + RNG.normal(0, noise, pos.shape)
    if extra is not None:
        pos = np.vstack([pos, extra])
    t0 = k * window_us
    return StarList(
        t_us=t0 + window_us,
        t_start_us=t0,
        t_end_us=t0 + window_us,
        x_px=pos[:, 0],
        y_px=pos[:, 1],
        weight=np.full(len(pos), 100.0),
        n_pixels=np.full(len(pos), 9),
        sigma_major_px=np.ones(len(pos)),
        sigma_minor_px=np.ones(len(pos)),
        t_mean_us=np.full(len(pos), t0 + window_us / 2),
    )


def run(lists, **params):
    h = BlockHarness(StarTracker, params)
    for s in lists:
        h.feed("stars", s, at_us=s.t_end_us)
    return h, h.outputs["estimate"]


def test_acquires_on_three_stars_then_tracks_the_translation():
    lists = [stars(0, which=[0, 1]), stars(1, which=[0, 1, 2])]
    lists += [stars(k, t=(0.8 * k, -0.5 * k)) for k in range(2, 30)]
    h, est = run(lists)
    assert [e.state for e in est[:2]] == ["acquiring", "tracking"]
    assert not est[0].valid and est[1].valid and est[1].x_px == 0.0
    assert est[1].origin_t_us == 150_000
    for k, e in enumerate(est[2:], start=2):
        assert e.valid and e.inliers >= 3
        assert e.x_px == pytest.approx(0.8 * k, abs=0.05) and e.y_px == pytest.approx(
            -0.5 * k, abs=0.05
        )
        assert e.t_us == k * 100_000 + 50_000  # the events' mean time, not the window end
    assert np.all(np.diag(est[-1].cov_px2) > 0)


def test_a_sudden_jump_of_tens_of_pixels_is_followed_in_the_same_window():
    lists = [stars(k, t=(0.1 * k, 0)) for k in range(10)]
    lists += [stars(k, t=(0.1 * k + 45.0, -30.0)) for k in range(10, 15)]
    _, est = run(lists)
    assert all(e.valid for e in est)
    assert est[10].x_px == pytest.approx(46.0, abs=0.1) and est[10].y_px == pytest.approx(
        -30, abs=0.1
    )


def test_fewer_than_three_stars_then_lost_then_reacquired():
    lists = [stars(k) for k in range(5)]
    lists += [stars(k, which=[3, 4]) for k in range(5, 12)]  # occlusion: two stars left
    lists += [stars(k, which=[]) for k in range(12, 15)]  # none at all, empty lists
    lists += [stars(k, t=(12.0, 3.0)) for k in range(15, 20)]  # back, after a slew
    h, est = run(lists, lost_after=5)
    assert all(not e.valid for e in est[5:15])
    assert [e.state for e in est[5:15]][-1] == "lost"
    assert est[15].valid and est[15].state == "tracking"
    assert est[15].x_px == pytest.approx(12.0, abs=0.1) and est[15].y_px == pytest.approx(
        3.0, abs=0.1
    )
    h.stop()
    assert h.metrics["block_reacquisitions"] == 1


def test_stars_entering_and_leaving_keep_the_estimate_continuous():
    # the field slides 600 px to the left: every star of the first map leaves, new ones come
    sky = np.column_stack([RNG.uniform(0, 2000, 60), RNG.uniform(50, 670, 60)])
    lists = []
    for k in range(120):
        t = np.array([-5.0 * k, 0.0])
        pos = sky + t
        pos = pos[(pos[:, 0] > 10) & (pos[:, 0] < 1270)]
        n = len(pos)
        lists.append(
            StarList(
                t_us=(k + 1) * 100_000,
                t_start_us=k * 100_000,
                t_end_us=(k + 1) * 100_000,
                x_px=pos[:, 0],
                y_px=pos[:, 1],
                weight=np.full(n, 50.0),
                n_pixels=np.full(n, 9),
                sigma_major_px=np.ones(n),
                sigma_minor_px=np.ones(n),
                t_mean_us=np.full(n, k * 100_000 + 50_000.0),
            )
        )
    _, est = run(lists)
    assert all(e.valid for e in est)
    assert est[-1].x_px == pytest.approx(-5.0 * 119, abs=0.01)
    assert est[-1].map_stars < 60


def test_spurious_detections_do_not_pull_the_estimate():
    junk = RNG.uniform(0, 1280, (15, 2))
    lists = [stars(k, t=(0.5 * k, 0.0), extra=junk + k) for k in range(20)]
    _, est = run(lists)
    assert est[-1].x_px == pytest.approx(9.5, abs=0.05) and est[-1].inliers == 12


def test_a_dark_field_keeps_its_map_and_comes_back_where_it_was():
    """The whole field dark for longer than ``drop_after`` windows (the realistic
    exposure's stars stop firing for 0.4 s: 40 windows at 100 Hz). The first windows back
    see 3 stars 2 px off (one-sided blobs) beside the rest where they were. Had the dark
    windows counted as misses, the map would keep only those 3 and rebuild the rest from
    their biased translation: the field then held 2 px away for good."""
    lists = [stars(k) for k in range(5)]
    lists += [stars(k, which=[]) for k in range(5, 35)]  # dark: 30 windows > drop_after 20
    biased = SKY[:3] + 2.0
    lists += [stars(35, which=[], extra=biased)]
    lists += [stars(36, which=list(range(3, 12)), extra=biased)]
    lists += [stars(k) for k in range(37, 45)]
    h, est = run(lists, drop_after=20)
    assert all(e.valid for e in est[37:])
    assert max(abs(e.x_px) for e in est[37:]) < 0.1 and max(abs(e.y_px) for e in est[37:]) < 0.1
    assert est[-1].map_stars == 12
