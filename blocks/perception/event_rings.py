"""The event tracker's two rings of recent events (``event_core.py``): the free events,
kept in time order so that they can leave the motion-compensated grid again, and the
newest ON events, kept to match an attitude step on. Their head and tail counters live in
the tracker's counter array, which the compiled loop (``event_kernels.py``) advances."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.perception import event_kernels as k

ON_RING = 1 << 14  # the newest ON events kept (a power of two: the loop wraps by mask)


def pow2(n: int) -> int:
    """The smallest power of two at least ``n`` (and at least 16)."""
    return 1 << max(int(n - 1).bit_length(), 4)


class FreeRing:
    """Free events (their grid cell and offsets in it, pixel, polarity, time) in time
    order, between the counters FREE_TAIL and FREE_HEAD; grows as needed."""

    def __init__(self, cap: int = 1 << 16) -> None:
        self._alloc(cap)

    def _alloc(self, cap: int) -> None:
        self.cell = np.zeros(cap, np.int64)
        self.dx = np.zeros(cap, np.float32)
        self.dy = np.zeros(cap, np.float32)
        self.x = np.zeros(cap, np.int16)
        self.y = np.zeros(cap, np.int16)
        self.p = np.zeros(cap, np.int8)
        self.t = np.zeros(cap, np.int64)

    def arrays(self) -> tuple:
        """The arrays in the order the compiled loop takes them."""
        return self.cell, self.dx, self.dy, self.x, self.y, self.p, self.t

    def ensure(self, ctr: np.ndarray, n_new: int) -> None:
        """Room for ``n_new`` more events (a copy, in order, into a bigger ring if not)."""
        tail, head = int(ctr[k.FREE_TAIL]), int(ctr[k.FREE_HEAD])
        cap = self.t.size
        if head - tail + n_new <= cap:
            return
        order = np.arange(tail, head) % cap
        old = [a[order] for a in self.arrays()]
        self._alloc(pow2(head - tail + n_new))
        for a, v in zip(self.arrays(), old, strict=True):
            a[: v.size] = v
        ctr[k.FREE_TAIL], ctr[k.FREE_HEAD] = 0, head - tail

    def expire(self, ctr: np.ndarray, grid: np.ndarray, before_us: int) -> None:
        """Events older than ``before_us`` leave the grid (all of them: the largest int)."""
        k.expire_free(before_us, ctr, grid, self.cell, self.dx, self.dy, self.t)

    def since(self, ctr: np.ndarray, since_us: int, on_only: bool, most: int):
        """(x, y) of the free events since ``since_us``, the newest ``most`` at most, in time
        order; ``on_only``: ON events, where the stars are now (after a step, the pixels
        they left fire OFF events for tens of ms)."""
        tail, head = int(ctr[k.FREE_TAIL]), int(ctr[k.FREE_HEAD])
        return _newest(self.x, self.y, self.p, self.t, tail, head, since_us, on_only, most)

    def dense_since(self, ctr: np.ndarray, since_us: int, grid_of, min_patch: float,
                    most: int):  # fmt: skip
        """(x, y) of the free ON events since ``since_us`` whose 3 x 3 patch of the grid
        (``grid_of``: the map's grid, its masks and width) holds ``min_patch`` free events
        or more, the newest ``most`` at most, in time order."""
        tail, head = int(ctr[k.FREE_TAIL]), int(ctr[k.FREE_HEAD])
        dense = (self.cell, *grid_of, float(min_patch))
        return _newest(self.x, self.y, self.p, self.t, tail, head, since_us, True, most, dense)


class OnRing:
    """The newest ON_RING ON events, assigned to a star or not (the loop overwrites the
    oldest), below the counter ON_HEAD."""

    def __init__(self) -> None:
        self.x = np.zeros(ON_RING, np.int16)
        self.y = np.zeros(ON_RING, np.int16)
        self.t = np.full(ON_RING, -1, np.int64)

    def since(self, ctr: np.ndarray, since_us: int, most: int):
        """(x, y) of the ON events since ``since_us``, the newest ``most`` at most (and of
        the newest ON_RING), in time order: a step's vote then weighs where the stars were
        against where they are now."""
        head = int(ctr[k.ON_HEAD])
        # all ON events: no polarity column, so none is read (on_only False)
        return _newest(self.x, self.y, self.x, self.t, max(head - ON_RING, 0), head, since_us,
                       False, most)  # fmt: skip


def _newest(x, y, p, t, tail, head, since_us, on_only, most, dense=None):
    out_x, out_y = np.empty(most), np.empty(most)
    first = k.newest_events(x, y, p, t, tail, head, since_us, on_only, out_x, out_y, dense)
    return out_x[first:], out_y[first:]
