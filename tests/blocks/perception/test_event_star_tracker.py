"""EventStarTracker (perception v2) on synthetic event streams: stars whose events fall
around their true positions, uniform noise, hot pixels, steps, flashes, other sensors."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.messages.events import EVENT_DTYPE
from ultrafine.blocks.messages.perception import EventBatch
from ultrafine.blocks.messages.stage import StageState
from ultrafine.blocks.perception.event_star_tracker import EventStarTracker
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.tools.synthetic_events import random_sky as sky
from ultrafine.tools.synthetic_events import star_events as events_of
from ultrafine.tools.synthetic_events import still

TICK_US = 10_000


def run(stream, ticks, params=None, width=1280, height=720, window_ticks=1):
    """Feed ``ticks`` windows of ``stream(t0, t1)``; windows of ``window_ticks`` ticks slide
    by one tick (their events overlap). Returns the published states."""
    h = BlockHarness(EventStarTracker, params or {}, outputs=("state",))
    history = []
    for i in range(ticks):
        t0, t1 = i * TICK_US, (i + 1) * TICK_US
        history.append(stream(t0, t1))
        ev = np.concatenate(history[-window_ticks:])
        start = max(t1 - window_ticks * TICK_US, 0)
        h.feed("events", EventBatch(t_us=t1, t_start_us=start, t_end_us=t1, width=width,
                                    height=height, events=ev))  # fmt: skip
    h.block.stop()
    return h.outputs["state"], h.metrics


def errors(states, truth, after_us=300_000):
    """Estimate minus truth at each valid estimate after ``after_us``, less the mean."""
    rows = [(s.t_us, s.x_px, s.y_px) for s in states if s.valid and s.t_us >= after_us]
    a = np.array(rows)
    err = a[:, 1:] - truth(a[:, 0])
    return err - err.mean(axis=0), len(rows)


def test_a_still_field_is_tracked_to_a_fraction_of_a_pixel():
    rng = np.random.default_rng(1)
    stars = sky(rng, 12)
    states, _ = run(lambda a, b: events_of(rng, stars, still, a, b), 100)
    err, n = errors(states, still)
    assert n >= 60 and np.sqrt((err**2).sum(axis=1).mean()) < 0.1
    assert states[-1].state == "tracking" and states[-1].map_stars >= 12


def test_a_drift_is_followed_and_the_velocity_estimated():
    rng = np.random.default_rng(2)
    stars = sky(rng, 10)

    def drift(t):  # 40 px/s in x, -20 px/s in y
        t = np.asarray(t, dtype=float) / 1e6
        return np.column_stack([40 * t, -20 * t])

    states, _ = run(lambda a, b: events_of(rng, stars, drift, a, b), 150)
    err, _ = errors(states, drift)
    assert np.abs(err).max() < 0.5
    last = states[-1]
    assert last.vx_px_s == pytest.approx(40, abs=5) and last.vy_px_s == pytest.approx(-20, abs=5)


def test_an_attitude_step_is_followed_without_overshoot():
    rng = np.random.default_rng(3)
    stars = sky(rng, 12)
    step_us = 600_000

    def jump(t):  # 9 px within 5 ms, then held
        f = np.clip((np.asarray(t, dtype=float) - step_us) / 5000, 0, 1)
        return np.column_stack([6 * f, -6.7 * f])

    states, m = run(lambda a, b: events_of(rng, stars, jump, a, b), 120)
    after = [s for s in states if s.valid and s.t_us >= step_us + 50_000]
    before = [s for s in states if s.valid and s.t_us < step_us]
    offset = np.array([before[-1].x_px, before[-1].y_px])  # the origin is the tracker's own
    err = np.array([[s.x_px, s.y_px] for s in after]) - offset - jump(step_us + 10_000)
    assert np.abs(err).max() < 0.5  # from 50 ms on: no overshoot, no ringing
    assert m["block_jumps"] >= 1


def test_a_platform_shaking_by_pixels_is_no_string_of_steps():
    rng = np.random.default_rng(9)
    stars = sky(rng, 15)
    draws = rng.normal(0, 2.0, (400, 2))  # 2 px per axis, redrawn every 10 ms (1e-7)

    def shake(t):
        return draws[(np.asarray(t) // 10_000).astype(int)]

    states, m = run(lambda a, b: events_of(rng, stars, shake, a, b), 300)
    # each draw offers a candidate step of pixels: taken, each would restart the filter
    # somewhere else (48 of them before the candidates were counted)
    assert m["block_jumps"] <= 5
    late = [s for s in states if s.t_us > 500_000]
    assert late and all(s.valid and s.state == "tracking" for s in late)


def test_a_flash_no_stars_and_too_few_stars_give_states_not_exceptions():
    rng = np.random.default_rng(4)
    stars = sky(rng, 2)

    def stream(a, b):
        if 300_000 <= a < 320_000:  # a flash: every pixel once
            ev = np.zeros(1280 * 720, EVENT_DTYPE)
            ev["x"], ev["y"] = np.tile(np.arange(1280), 720), np.repeat(np.arange(720), 1280)
            ev["t"] = rng.integers(a, b, ev.size)
            return ev[np.argsort(ev["t"], kind="stable")]
        return events_of(rng, stars, still, a, b)

    states, _ = run(stream, 60)
    assert {s.state for s in states} == {"acquiring"} and not any(s.valid for s in states)
    empty, _ = run(lambda a, b: np.zeros(0, EVENT_DTYPE), 20)
    assert all(s.state == "acquiring" and not s.valid for s in empty)


def test_a_stream_that_starts_after_a_silence_is_tracked_from_its_first_events():
    # a recording whose first event comes at 3 s: 300 empty windows before it. The flash
    # test's event rate was learnt from them (0), and every window after was a flash
    rng = np.random.default_rng(14)
    stars = sky(rng, 10)

    def stream(a, b):
        return events_of(rng, stars, still, a, b) if a >= 3_000_000 else np.zeros(0, EVENT_DTYPE)

    states, _ = run(stream, 400)
    late = [s for s in states if s.t_us >= 3_400_000]
    assert late and all(s.valid and s.state == "tracking" for s in late)
    err, n = errors(states, still, after_us=3_400_000)
    assert n == len(late) and np.sqrt((err**2).sum(axis=1).mean()) < 0.1


def test_a_flash_that_lasts_is_the_scenes_new_level():
    # the background noise rises 100-fold at 1 s and stays (a bright limb entering the
    # field): a flash at first, then within FLASH_US the level the rate is learnt from
    rng = np.random.default_rng(15)
    stars = sky(rng, 10)

    def stream(a, b):
        noise = 20_000.0 if a < 1_000_000 else 2_000_000.0
        return events_of(rng, stars, still, a, b, noise_hz=noise)

    states, _ = run(stream, 200)
    by_time = {s.t_us: s for s in states}
    assert by_time[900_000].valid
    assert all(by_time[t].valid for t in range(1_300_000, 2_000_001, TICK_US))


def test_a_star_field_that_disappears_is_lost_then_found_again():
    rng = np.random.default_rng(5)
    stars = sky(rng, 10)

    def stream(a, b):
        if 600_000 <= a < 900_000:
            return events_of(rng, stars[:0], still, a, b)  # a cloud: noise only
        return events_of(rng, stars, still, a, b)

    states, _ = run(stream, 130)
    by_time = {s.t_us: s for s in states}
    assert by_time[850_000].state == "lost" and not by_time[850_000].valid
    assert by_time[1_300_000].state == "tracking" and by_time[1_300_000].valid


def test_a_field_lost_while_moving_is_not_coasted_away():
    rng = np.random.default_rng(6)
    stars = sky(rng, 10)

    def drift(t):  # 60 px/s in x
        return np.column_stack([60 * np.asarray(t, dtype=float) / 1e6, np.zeros(len(t))])

    def stream(a, b):  # the stars gone from 0.8 s on (a cloud): noise only
        return events_of(rng, stars[:0] if a >= 800_000 else stars, drift, a, b)

    states, _ = run(stream, 200)
    x = {s.t_us: s.x_px for s in states}
    assert states[60].vx_px_s == pytest.approx(60, abs=8)  # followed while seen
    # no event confirms the velocity after 0.4 s of silence: kept, it carried the
    # estimate 40 px further from 1.3 to 2 s, out of any step's search in time
    assert abs(x[2_000_000] - x[1_300_000]) < 2.0


def test_hot_pixels_are_dropped_and_do_not_become_stars():
    rng = np.random.default_rng(6)
    stars = sky(rng, 8)
    hot = [(100, 100), (640, 360), (1000, 600)]
    states, m = run(lambda a, b: events_of(rng, stars, still, a, b, hot=hot), 80)
    assert m["block_hot_pixel_events"] > 0.8 * 3 * 500 * 0.8
    assert states[-1].map_stars == 8
    err, _ = errors(states, still)
    assert np.sqrt((err**2).sum(axis=1).mean()) < 0.1


def test_another_sensor_geometry_works():
    rng = np.random.default_rng(7)
    stars = sky(rng, 8, 640, 480)

    def drift(t):
        t = np.asarray(t, dtype=float) / 1e6
        return np.column_stack([15 * t, 10 * t])

    states, _ = run(lambda a, b: events_of(rng, stars, drift, a, b, width=640, height=480,
                                           noise_hz=5000), 100, width=640, height=480)  # fmt: skip
    err, n = errors(states, drift)
    assert n >= 60 and np.abs(err).max() < 0.5


def test_sliding_windows_give_what_tiling_windows_give():
    def stream_for(seed):
        rng = np.random.default_rng(seed)
        stars = sky(rng, 10)
        return lambda a, b: events_of(rng, stars, still, a, b)

    tiling, _ = run(stream_for(8), 60)
    sliding, _ = run(stream_for(8), 60, window_ticks=20)  # 200 ms windows, 10 ms hop
    assert [(s.t_us, s.x_px, s.y_px, s.valid) for s in sliding] == [
        (s.t_us, s.x_px, s.y_px, s.valid) for s in tiling
    ]


def test_estimates_are_stamped_at_the_newest_events_less_the_latency():
    rng = np.random.default_rng(9)
    stars = sky(rng, 8)
    states, _ = run(lambda a, b: events_of(rng, stars, still, a, b), 40, {"latency_ms": 35.0})
    assert [s.t_us for s in states] == [(i + 1) * TICK_US - 35_000 for i in range(40)]
    assert [s.t_end_us for s in states] == [(i + 1) * TICK_US for i in range(40)]


def test_events_outside_the_declared_sensor_are_dropped_counted_and_named():
    rng = np.random.default_rng(10)
    stars = sky(rng, 8)
    h = BlockHarness(EventStarTracker, outputs=("state",))
    for i in range(30):
        ev = events_of(rng, stars, still, i * TICK_US, (i + 1) * TICK_US)
        # the stream says 1280 x 600: the stars below row 600 are off its sensor
        h.feed("events", EventBatch(t_us=(i + 1) * TICK_US, t_start_us=i * TICK_US,
                                    t_end_us=(i + 1) * TICK_US, width=1280, height=600,
                                    events=ev))  # fmt: skip
    h.block.stop()
    assert h.metrics["block_outside_events"] > 0
    assert len(h.context.warnings) == 1 and "1280 x 600" in h.context.warnings[0]
    # the stars on the declared sensor are tracked, and only they are in the map
    last = h.outputs["state"][-1]
    assert last.state == "tracking" and last.map_stars == int((stars[:, 1] < 600).sum())


def test_a_recording_that_starts_inside_a_step_is_tracked_from_its_first_windows():
    rng = np.random.default_rng(11)
    stars = sky(rng, 12)

    def settling(t):  # the file starts 2 ms into a 10 ms step of 8 px
        f = np.clip((np.asarray(t, dtype=float) + 2000) / 10_000, 0, 1)
        return np.column_stack([8 * f, 0 * f])

    states, _ = run(lambda a, b: events_of(rng, stars, settling, a, b), 60)
    first = next(i for i, s in enumerate(states) if s.valid)
    assert first <= 5  # within 50 ms
    err, n = errors(states, settling, after_us=100_000)
    assert n >= 45 and np.abs(err).max() < 0.3


def test_a_long_window_is_worked_through_as_short_ticks():
    def stream_for(seed):
        rng = np.random.default_rng(seed)
        stars = sky(rng, 10)

        def drift(t):
            t = np.asarray(t, dtype=float) / 1e6
            return np.column_stack([20 * t, 5 * t])

        return lambda a, b: events_of(rng, stars, drift, a, b)

    make = stream_for(12)
    chunks = [make(i * TICK_US, (i + 1) * TICK_US) for i in range(100)]
    short, _ = run(lambda a, b: chunks[a // TICK_US], 100)
    h = BlockHarness(EventStarTracker, outputs=("state",))
    for i in range(10):  # the same events in 100 ms windows
        t0, t1 = i * 10 * TICK_US, (i + 1) * 10 * TICK_US
        ev = np.concatenate(chunks[i * 10 : (i + 1) * 10])
        h.feed("events", EventBatch(t_us=t1, t_start_us=t0, t_end_us=t1, events=ev))
    long = h.outputs["state"]
    assert [(s.x_px, s.y_px, s.valid) for s in long] == [
        (s.x_px, s.y_px, s.valid) for s in short[9::10]
    ]


def test_the_stage_motion_is_taken_out_of_the_events():
    """A closed loop: the stage jumps 4 px every 100 ms under a drifting field. Fed the
    stage's reports, the tracker follows the field's own drift (no steps found, its velocity)
    and reports the image where it is; without them the stage's moves look like steps."""
    rng = np.random.default_rng(11)
    stars = sky(rng, 12)
    pitch_um = 4.86

    def stage_um(t):  # a square wave of 20 um in x, 10 um in y, 10 Hz, between windows' ends
        on = ((np.asarray(t, dtype=float) + 5000) // 50_000) % 2
        return np.column_stack([20.0 * on, -10.0 * on])

    def field(t):  # the sky's own drift: 30 px/s in x
        t = np.asarray(t, dtype=float) / 1e6
        return np.column_stack([30 * t, 0 * t])

    def image(t):  # a stage move of +d um moves the image by -d / pitch px
        return field(t) - stage_um(t) / pitch_um

    results = {}
    for wired in (True, False):
        rng = np.random.default_rng(12)
        h = BlockHarness(EventStarTracker, {}, outputs=("state",))
        for i in range(120):
            t0, t1 = i * TICK_US, (i + 1) * TICK_US
            if wired:
                for t in range(t0, t1, 1000):  # the stage reports at 1 kHz
                    x, y = stage_um(t)[0]
                    h.feed("stage", StageState(t_us=t, x_um=float(x), y_um=float(y)))
            ev = events_of(rng, stars, image, t0, t1)
            h.feed("events", EventBatch(t_us=t1, t_start_us=t0, t_end_us=t1, width=1280,
                                        height=720, events=ev))  # fmt: skip
        h.block.stop()
        results[wired] = h.outputs["state"], h.metrics
    states, m = results[True]
    err, n = errors(states, image)
    assert m["block_jumps"] == 0 and n >= 80
    assert np.sqrt((err**2).sum(axis=1).mean()) < 0.3
    assert states[-1].vx_px_s == pytest.approx(30, abs=5)
    blind, m_blind = results[False]
    err_blind, _ = errors(blind, image)
    # blind, the stage's moves look like steps (several taken) and the image is lost by pixels
    assert m_blind["block_jumps"] >= 2 and np.sqrt((err_blind**2).sum(axis=1).mean()) > 1.0


def test_a_step_into_a_slew_is_followed_at_the_slews_speed():
    rng = np.random.default_rng(5)
    stars = sky(rng, 12)
    step_us = 600_000

    def step_then_slew(t):  # 8 px within 5 ms, then on at 60 px/s
        t = np.asarray(t, dtype=float)
        f = np.clip((t - step_us) / 5000, 0, 1)
        on = np.clip(t - step_us - 5000, 0, None) / 1e6
        return np.column_stack([8 * f + 60 * on, -4 * f - 30 * on])

    states, _ = run(lambda a, b: events_of(rng, stars, step_then_slew, a, b), 150)
    before = [s for s in states if s.valid and s.t_us < step_us]
    offset = np.array([before[-1].x_px, before[-1].y_px])
    after = [s for s in states if s.valid and s.t_us >= step_us + 150_000]
    err = np.array([[s.x_px, s.y_px] for s in after]) - offset
    err -= step_then_slew(np.array([s.t_us for s in after]))
    # held at the velocity from before the step, the field would be left 9 px behind by
    # the time the step settled (400 ms): the events show it moving on
    assert np.abs(err).max() < 1.0
    assert after[-1].vx_px_s == pytest.approx(60, abs=8)
