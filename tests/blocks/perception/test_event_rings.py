"""The event tracker's rings of recent events (event_rings.py) and the compiled per-tick
upkeep (event_tick_kernels.py), against plain numpy."""

import numpy as np

from ultrafine.blocks.perception import event_kernels as k
from ultrafine.blocks.perception import event_tick_kernels as tk
from ultrafine.blocks.perception.event_map import CONFIRMED, PROBATION, StarMap
from ultrafine.blocks.perception.event_rings import ON_RING, FreeRing, OnRing


def _fill_free(ring: FreeRing, ctr: np.ndarray, t: np.ndarray, p: np.ndarray) -> None:
    cap = ring.t.size
    for i, (ti, pi) in enumerate(zip(t, p, strict=True)):
        j = int(ctr[k.FREE_HEAD]) % cap
        ring.x[j], ring.y[j], ring.p[j], ring.t[j] = i % 1000, i // 1000, pi, ti
        ctr[k.FREE_HEAD] += 1


def test_free_ring_gives_the_newest_events_since_a_time_across_the_wrap():
    ring, ctr = FreeRing(cap=64), np.zeros(10, np.int64)
    t = np.arange(100) * 10  # 100 events into 64 slots: the ring wrapped
    p = np.where(np.arange(100) % 3 == 0, -1, 1).astype(np.int8)
    _fill_free(ring, ctr, t, p)
    ctr[k.FREE_TAIL] = 100 - 64
    x, _ = ring.since(ctr, 700, on_only=False, most=1000)
    assert x.tolist() == list(range(70, 100))  # time order, from the first at 700 us
    x, _ = ring.since(ctr, 700, on_only=True, most=1000)
    assert x.tolist() == [i for i in range(70, 100) if i % 3 != 0]
    x, _ = ring.since(ctr, 0, on_only=False, most=5)  # the newest 5; the tail bounds it
    assert x.tolist() == [95, 96, 97, 98, 99]
    x, _ = ring.since(ctr, 0, on_only=False, most=1000)
    assert x.tolist() == list(range(36, 100))  # only what is live
    assert ring.since(ctr, 10_000, on_only=False, most=10)[0].size == 0


def test_on_ring_keeps_the_newest_on_ring_events():
    ring, ctr = OnRing(), np.zeros(10, np.int64)
    n = ON_RING + 100
    for i in range(n):
        j = i & (ON_RING - 1)
        ring.x[j], ring.y[j], ring.t[j] = i % 30000, 0, i
    ctr[k.ON_HEAD] = n
    x, _ = ring.since(ctr, 0, 2 * ON_RING)
    assert x.size == ON_RING and x[0] == 100 % 30000 and x[-1] == (n - 1) % 30000
    x, _ = ring.since(ctr, n - 3, 100)
    assert x.tolist() == [(n - 3) % 30000, (n - 2) % 30000, (n - 1) % 30000]


def test_drop_stars_takes_out_the_silent_and_those_off_the_sensor_and_unmarks_them():
    m = StarMap(1280, 720, gate_px=5.0)
    places = [(100.0, 100.0), (640.0, 360.0), (1300.0, 100.0), (200.0, 600.0)]
    for j, pos in enumerate(places):
        m.star_state[j], m.star_m[j], m.star_last[j] = CONFIRMED, pos, 1_000_000
        m.mark(j)
    m.star_last[3] = 0  # silent for a second
    m.star_state[1] = PROBATION
    m.drop(1_000_000, np.zeros(2), silent_us=500_000)
    assert m.star_state.tolist()[:4] == [CONFIRMED, PROBATION, 0, 0]
    assert set(np.unique(m.star_cell)) == {-1, 0, 1}  # the dropped stars' cells are free


def test_count_seen_counts_confirmed_stars_only():
    state = np.array([CONFIRMED, CONFIRMED, PROBATION, 0, CONFIRMED], np.int8)
    ticks = np.array([3, 0, 5, 0, 1])
    last = np.array([100, 50, 100, 100, 90])
    assert tk.count_seen(state, ticks, last, 80) == (2, 2)
    assert tk.count_seen(state, ticks, last, 95) == (2, 1)


def test_dense_free_events_keep_the_on_events_of_patches_that_stand_out():
    m = StarMap(1280, 720, gate_px=5.0)
    ring, ctr = FreeRing(cap=256), np.zeros(10, np.int64)
    rng = np.random.default_rng(3)
    # a star's new place (cell 50, 20 and its neighbours) among isolated noise events
    star = [(50 + rng.integers(-1, 2), 20 + rng.integers(-1, 2)) for _ in range(30)]
    noise = [(int(rng.integers(100, 300)), int(rng.integers(60, 170))) for _ in range(100)]
    cells = star + noise
    order = rng.permutation(len(cells))
    for i, n in enumerate(order):
        cx, cy = cells[n]
        cell = (cx & m.mask_x) + (cy & m.mask_y) * m.grid_w
        m.grid[cell, 0] += 1
        j = int(ctr[k.FREE_HEAD]) % ring.t.size
        ring.cell[j], ring.x[j], ring.y[j] = cell, cx * k.CELL_PX, cy * k.CELL_PX
        ring.p[j], ring.t[j] = (1 if i % 4 else -1), i
        ctr[k.FREE_HEAD] += 1
    grid_of = (m.grid, m.mask_x, m.mask_y, m.grid_w)
    x, y = ring.dense_since(ctr, 0, grid_of, min_patch=10, most=1000)
    on_star = sum(1 for i, n in enumerate(order) if n < len(star) and i % 4)
    assert x.size == on_star and set(x // k.CELL_PX) <= {49, 50, 51}
    assert set(y // k.CELL_PX) <= {19, 20, 21}
    newest = ring.dense_since(ctr, 0, grid_of, min_patch=10, most=3)[0]
    assert newest.size == 3 and newest.tolist() == x[-3:].tolist()  # the newest, in order
    assert ring.dense_since(ctr, 0, grid_of, min_patch=1000, most=10)[0].size == 0


def test_a_patchs_event_count_is_the_patch_helpers_also_where_the_grid_wraps():
    m = StarMap(640, 480, gate_px=5.0)
    rng = np.random.default_rng(8)
    m.grid[:, 0] = rng.integers(0, 4, m.grid.shape[0])
    for cx, cy in [(0, 0), (m.mask_x, m.mask_y), (17, 0), (0, 33), (40, 50)]:
        n = k.patch(m.grid, cx, cy, 1, m.mask_x, m.mask_y, m.grid_w)[0]
        assert k.patch_events(m.grid, cx, cy, m.mask_x, m.mask_y, m.grid_w) == n
