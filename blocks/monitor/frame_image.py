"""The event frame as a PNG for the page: kept events white, denoised-away events dim red."""

from __future__ import annotations

import cv2
import numpy as np

from ultrafine.blocks.messages.perception import EventFrame

KEPT_BGR = (255, 255, 255)
REMOVED_BGR = (70, 70, 190)


def frame_png(frame: EventFrame, clean: EventFrame | None = None) -> bytes:
    """PNG bytes of ``frame`` (width x height): every pixel that saw an event is lit; with
    ``clean`` (the same window after the denoisers), those it removed are drawn dim red."""
    img = np.zeros((frame.height, frame.width, 3), dtype=np.uint8)
    if len(frame):
        same = clean is not None and clean.t_end_us == frame.t_end_us
        img[frame.y, frame.x] = REMOVED_BGR if same else KEPT_BGR
        if same and len(clean):
            img[clean.y, clean.x] = KEPT_BGR
    ok, png = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 3])
    if not ok:  # pragma: no cover - OpenCV encodes any uint8 image
        raise RuntimeError("PNG encoding failed")
    return png.tobytes()
