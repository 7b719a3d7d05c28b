"""The attitude-step helpers of the event tracker (event_steps.py)."""

import numpy as np

from ultrafine.blocks.perception.event_steps import VelocityHistory


def test_the_velocity_history_gives_the_newest_before_a_time():
    h = VelocityHistory(keep=4)
    now = np.array([9.0, 9.0])
    assert (h.before(100, now) == now).all()  # nothing kept yet: now
    for i in range(6):  # the oldest two are overwritten
        h.add(10 * i, float(i), -float(i))
    assert (h.before(35, now) == [3.0, -3.0]).all()
    assert (h.before(50, now) == [5.0, -5.0]).all()
    assert (h.before(0, now) == [2.0, -2.0]).all()  # none that old: the oldest kept
