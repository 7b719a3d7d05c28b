"""The event tracker's star map (event_map.py): the probation stars' fits."""

import numpy as np

from ultrafine.blocks.perception.event_map import PROBATION, StarMap


def _probation_star(m: StarMap, j: int, pos, vel, t0_us: int, t_s: np.ndarray) -> None:
    """Star ``j`` on probation since ``t0_us``, with events at times ``t_s`` (s after it)
    exactly on a line from ``pos`` at ``vel`` (px/s): its sums as the per-event loop keeps them."""
    x, y = pos[0] + vel[0] * t_s, pos[1] + vel[1] * t_s
    m.star_state[j], m.star_t0[j], m.star_n[j] = PROBATION, t0_us, t_s.size
    m.star_sum[j] = [x.sum(), y.sum(), t_s.sum(), (t_s**2).sum(), (x * t_s).sum(),
                     (y * t_s).sum()]  # fmt: skip
    m.star_m[j] = pos
    m.mark(j)


def test_probation_stars_are_fitted_and_their_gates_follow():
    m = StarMap(640, 480, gate_px=5.0)
    t_s = np.linspace(0.0, 0.04, 9)
    _probation_star(m, 0, (100.0, 200.0), (50.0, -25.0), 1_000_000, t_s)
    _probation_star(m, 1, (300.0, 100.0), (0.0, 0.0), 1_000_000, t_s[:4])  # too few events
    fits = m.fit_probation(1_050_000, to_fit=True)
    assert fits[0, 5] == 1 and fits[1, 5] == 0
    np.testing.assert_allclose(fits[0, :2], [102.5, 198.75])  # where it is 50 ms on
    np.testing.assert_allclose(fits[0, 2:4], [50.0, -25.0])
    np.testing.assert_allclose(fits[0, 4], 9 * np.var(t_s))
    np.testing.assert_allclose(m.star_m[0], [102.5, 198.75])
    on = np.flatnonzero(m.star_cell == 0)
    cx, cy = on % m.grid_w * 4 + 2, on // m.grid_w * 4 + 2  # the marked cells' centres
    assert np.hypot(cx - 102.5, cy - 198.75).max() < 5 + 4  # about the new place only
    assert (m.star_m[1] == [300.0, 100.0]).all()
    after = m.fit_probation(1_050_000, to_fit=False)  # after the origin: to the mean
    np.testing.assert_allclose(m.star_m[0], [101.0, 199.5])
    assert after[0, 5] == 1
