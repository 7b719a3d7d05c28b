"""Stars in an event frame: blobs a few pixels wide, with event-weighted sub-pixel centroids."""

from __future__ import annotations

import numpy as np

from ultrafine.blocks.messages.perception import EventFrame, StarList
from ultrafine.blocks.perception.blobs import find_blobs
from ultrafine.runtime.block import Block, Input, Output, on
from ultrafine.runtime.params import Param, ParamError


class StarDetector(Block):
    """Finds blobs of events on a coarse grid, then measures each on the full-resolution
    pixels around it: centroid weighted by event counts, spread along its axes, size.

    Single hot pixels (fewer than ``min_pixels`` pixels), streaks (elongation above
    ``max_elongation``), blobs cut by the sensor's edge, and blobs that do not stand out of
    the frame's mean density (a flash) are rejected and counted.
    """

    frame = Input(EventFrame, doc="event frame (denoised or not)")
    stars = Output(StarList, doc="detected stars")
    cell_px = Param(4, doc="coarse grid cell for finding blobs", unit="px", min=2, max=32)
    radius_px = Param(
        5.0,
        doc="radius around a blob's first centroid used to measure it",
        unit="px",
        gt=0.5,
        max=50,
    )
    min_events = Param(4, doc="fewest events in a blob", min=1)
    min_pixels = Param(3, doc="fewest distinct pixels in a blob (a hot pixel has one)", min=1)
    max_elongation = Param(4.0, doc="largest ratio of a blob's major to minor spread", gt=1)
    edge_margin_px = Param(
        5.0,
        doc="blobs closer than this to the sensor's edge are not measured (the edge cuts them)",
        unit="px",
        min=0,
    )
    contrast = Param(
        10.0,
        doc="a blob needs this many times the events of an average patch of its size "
        "(a flash lifts every patch)",
        min=0,
    )
    polarity = Param(
        "both",
        doc="which events make a centroid: both, or ON only (where the star is now)",
        choices=("both", "on"),
    )

    @classmethod
    def check_params(cls, v: dict) -> None:
        if v["radius_px"] > 2 * v["cell_px"] + 0.5 * v["cell_px"]:
            raise ParamError(
                "radius_px must stay within the 3 x 3 cells around a blob (<= 2.5 cell_px)"
            )

    @on(frame)
    def detect(self, f: EventFrame) -> None:
        weights = f.count if self.polarity == "both" else f.on_count
        # a flash lights the whole sensor: a blob must stand out of the frame's mean density
        # (applied to the peaks already, so a flash costs no blob measurements)
        cells = -(-f.width // self.cell_px) * -(-f.height // self.cell_px)
        background = 9.0 * float(weights.sum()) / cells  # mean weight of 3 x 3 cells
        threshold = self.min_events + self.contrast * background
        blobs = find_blobs(
            f.x,
            f.y,
            weights.astype(np.float64),
            f.t_mean_us,
            f.width,
            f.height,
            self.cell_px,
            self.radius_px,
            threshold,
        )
        ok = (blobs["n_pixels"] >= self.min_pixels) & (
            blobs["sigma_major"] <= self.max_elongation * np.maximum(blobs["sigma_minor"], 0.3)
        )
        # a blob cut by the sensor's edge has its centroid pulled inwards: not a measurement
        m = self.edge_margin_px
        ok &= (
            (blobs["x"] >= m - 0.5)
            & (blobs["x"] <= f.width - 0.5 - m)
            & (blobs["y"] >= m - 0.5)
            & (blobs["y"] <= f.height - 0.5 - m)
        )
        b = blobs[ok]
        self.stars.publish(
            StarList(
                t_us=f.t_us,
                t_start_us=f.t_start_us,
                t_end_us=f.t_end_us,
                x_px=b["x"],
                y_px=b["y"],
                weight=b["weight"],
                n_pixels=b["n_pixels"],
                sigma_major_px=b["sigma_major"],
                sigma_minor_px=b["sigma_minor"],
                t_mean_us=b["t_mean"],
                rejected=int((~ok).sum()),
            )
        )
