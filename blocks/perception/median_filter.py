"""The paper's median filter on the binary event frame, computed sparsely (or by OpenCV)."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.perception import EventFrame
from ultrafine.blocks.perception.neighbours import PixelGrid
from ultrafine.runtime.block import Block, Input, Output, on
from ultrafine.runtime.messages import take_rows
from ultrafine.runtime.params import Param


class MedianFilter(Block):
    """A k x k median of the binary event frame: a pixel is on when more than half of its
    window is. ``sparse`` (default) computes exactly what OpenCV's medianBlur gives (zero
    border), touching only pixels near events; ``opencv`` runs medianBlur on the dense
    frame; ``cupy`` runs it on a GPU. Pixels the filter turns on without events of their
    own get a count of 1."""

    frame = Input(EventFrame, doc="event frame")
    out = Output(EventFrame, doc="filtered event frame")
    ksize = Param(3, doc="window size", choices=(3, 5))
    backend = Param("sparse", doc="how to compute it", choices=("sparse", "opencv", "cupy"))

    def start(self) -> None:
        self._grid: PixelGrid | None = None
        if self.backend == "cupy":
            try:
                import cupy  # noqa: F401
                from cupyx.scipy import ndimage  # noqa: F401
            except ImportError:
                raise RuntimeError(
                    "MedianFilter backend 'cupy' needs CuPy with a CUDA GPU: "
                    "pip install cupy-cuda12x (or use backend: sparse)"
                ) from None

    @on(frame)
    def filter(self, f: EventFrame) -> None:
        if self.backend == "sparse":
            self.out.publish(self._sparse(f))
        else:
            self.out.publish(self._dense(f))

    def _sparse(self, f: EventFrame) -> EventFrame:
        if len(f) == 0:
            return f
        r = self.ksize // 2
        if self._grid is None or (self._grid.width, self._grid.height) != (f.width, f.height):
            self._grid = PixelGrid(f.width, f.height, r, dtype=np.uint8)  # marks are 0/1
        g, majority = self._grid, (self.ksize * self.ksize) // 2 + 1
        active = g.flat(f.x, f.y)
        g.mark(active)
        try:
            own = g.neighbourhood_sum(active)
            keep = own >= majority
            # a pixel without events turns on only next to pixels that are not isolated
            crowded = active[own >= 2]
            cand = _unique((crowded[:, None] + g.offsets[None, :]).ravel())
            cand = cand[(g.grid[cand] == 0) & g.inside(cand)]
            fill = cand[g.neighbourhood_sum(cand) >= majority]
        finally:
            g.clear(active)
        out = take_rows(f, np.flatnonzero(keep))  # by index: faster than the mask
        if fill.size == 0:
            return out
        fx, fy = g.unflat(fill)
        return _with_pixels(out, fx, fy)

    def _dense(self, f: EventFrame) -> EventFrame:
        img = f.to_dense()
        if self.backend == "opencv":
            import cv2

            med = cv2.medianBlur(np.pad(img, self.ksize // 2), self.ksize)
            med = med[self.ksize // 2 : -(self.ksize // 2), self.ksize // 2 : -(self.ksize // 2)]
        else:
            import cupy as cp
            from cupyx.scipy import ndimage

            med = cp.asnumpy(
                ndimage.median_filter(cp.asarray(img), size=self.ksize, mode="constant")
            )
        keep = med[f.y, f.x] > 0
        out = take_rows(f, keep)
        on_y, on_x = np.nonzero(med & (img == 0))
        return _with_pixels(out, on_x, on_y) if on_x.size else out


def _unique(a: np.ndarray) -> np.ndarray:
    """``np.unique(a)`` of a 1-d integer array, by sorting (numpy >= 2.3's ``np.unique``
    hashes, which is several times slower on these few thousand values)."""
    s = np.sort(a)
    first = np.empty(s.size, dtype=bool)
    first[:1] = True
    np.not_equal(s[1:], s[:-1], out=first[1:])
    return s[first]


def _with_pixels(f: EventFrame, x: np.ndarray, y: np.ndarray) -> EventFrame:
    """``f`` plus pixels (x, y) that the filter turned on, with count 1 at the window centre."""
    n = x.size
    t_mid = (f.t_start_us + f.t_end_us) / 2.0
    return EventFrame(
        t_us=f.t_us,
        t_start_us=f.t_start_us,
        t_end_us=f.t_end_us,
        width=f.width,
        height=f.height,
        x=np.concatenate([f.x, x.astype(np.uint16)]),
        y=np.concatenate([f.y, y.astype(np.uint16)]),
        count=np.concatenate([f.count, np.ones(n, np.uint32)]),
        on_count=np.concatenate([f.on_count, np.zeros(n, np.uint32)]),
        t_mean_us=np.concatenate([f.t_mean_us, np.full(n, t_mid)]),
    )
