"""Pointing disturbances and ground truth from the simulator."""

from __future__ import annotations

from typing import Any

from ultrafine.runtime.messages import Message, message


@message
class DriftSamples(Message):
    """Samples of the star field's drift on the sensor caused by the platform's pointing.

    The drift is the displacement of the star-field image along the sensor axes (+x
    right, +y down), expressed as an angle in arcsec; the line of sight moves by the
    opposite. ``x_arcsec``/``y_arcsec`` include jitter, ``nominal_*`` do not. The samples
    cover ``[t_start_us, t_end_us)``; they are published at or before ``t_start_us``.
    Between samples the drift is linear, except at ``jumps_us``.
    """

    t_start_us: int = 0
    t_end_us: int = 0
    times_us: Any = None  # int64 array
    x_arcsec: Any = None  # float64 arrays, one value per time
    y_arcsec: Any = None
    nominal_x_arcsec: Any = None
    nominal_y_arcsec: Any = None
    jumps_us: Any = None  # int64 times where the drift steps; a sample 1 us before holds the
    # old value, so interpolating between samples keeps the step sharp


@message
class PointingTruth(Message):
    """What the sensor really saw, sample by sample: the true star-field translation.

    ``x_px``/``y_px`` is where the star field is on the sensor relative to the start of
    the run (drift / IFOV minus stage displacement / pitch; NOTES.md convention),
    jitter included; ``nominal_*`` without jitter. ``stage_*_um`` is the stage position
    the simulator applied. ``stars_in_view`` counts stars whose image is on the sensor.
    """

    times_us: Any = None  # int64 array
    x_px: Any = None
    y_px: Any = None
    nominal_x_px: Any = None
    nominal_y_px: Any = None
    stage_x_um: Any = None
    stage_y_um: Any = None
    stars_in_view: int = 0
