"""The attitude-step helpers of the event tracker (event_steps.py)."""

import numpy as np

from ultrafine.blocks.perception.event_steps import VelocityHistory, percentile_90


def test_the_velocity_history_gives_the_newest_before_a_time():
    h = VelocityHistory(keep=4)
    now = np.array([9.0, 9.0])
    assert (h.before(100, now) == now).all()  # nothing kept yet: now
    for i in range(6):  # the oldest two are overwritten
        h.add(10 * i, float(i), -float(i))
    assert (h.before(35, now) == [3.0, -3.0]).all()
    assert (h.before(50, now) == [5.0, -5.0]).all()
    assert (h.before(0, now) == [2.0, -2.0]).all()  # none that old: the oldest kept


def test_the_90th_percentile_is_numpys_to_the_bit():
    rng = np.random.default_rng(5)
    for n in [1, 2, 3, 9, 10, 11, 39, 40] * 25:
        sizes = rng.exponential(3.0, n) if n % 2 else np.round(rng.uniform(0, 20, n), 1)
        assert percentile_90(sizes) == float(np.percentile(sizes, 90))
