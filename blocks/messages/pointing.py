"""Pointing disturbances and ground truth from the simulator."""

from __future__ import annotations

from typing import Any

from ultrafine.runtime.messages import Message, array, message, scalar


@message
class DriftSamples(Message):
    """Samples of the star field's drift on the sensor caused by the platform's pointing.

    The drift is the displacement of the star-field image along the sensor axes (+x
    right, +y down), expressed as an angle in arcsec; the line of sight moves by the
    opposite. ``x_arcsec``/``y_arcsec`` include jitter, ``nominal_*`` do not. The samples
    cover ``[t_start_us, t_end_us)``; they are published at or before ``t_start_us``.
    Between samples the drift is linear, except at ``jumps_us``.
    """

    t_start_us: int = scalar(0, "start of the samples' span (inclusive)")
    t_end_us: int = scalar(0, "end of the samples' span (exclusive)")
    times_us: Any = array("<i8", "(n,)", "sample times")
    x_arcsec: Any = array("<f8", "(n,)", "drift along x, jitter included")
    y_arcsec: Any = array("<f8", "(n,)", "drift along y, jitter included")
    nominal_x_arcsec: Any = array("<f8", "(n,)", "drift along x without jitter")
    nominal_y_arcsec: Any = array("<f8", "(n,)", "drift along y without jitter")
    # a sample 1 us before a jump holds the old value: interpolation keeps the step sharp
    jumps_us: Any = array("<i8", "(k,)", "times where the drift steps")


@message
class PointingTruth(Message):
    """What the sensor really saw, sample by sample: the true star-field translation.

    ``x_px``/``y_px`` is where the star field is on the sensor relative to the start of
    the run (drift / IFOV minus stage displacement / pitch; NOTES.md convention),
    jitter included; ``nominal_*`` without jitter. ``stage_*_um`` is the stage position
    the simulator applied. ``stars_in_view`` counts stars whose image is on the sensor.
    """

    times_us: Any = array("<i8", "(n,)", "sample times")
    x_px: Any = array("<f8", "(n,)", "the field's true translation along x, jitter included")
    y_px: Any = array("<f8", "(n,)", "the field's true translation along y, jitter included")
    nominal_x_px: Any = array("<f8", "(n,)", "the translation along x without jitter")
    nominal_y_px: Any = array("<f8", "(n,)", "the translation along y without jitter")
    stage_x_um: Any = array("<f8", "(n,)", "the stage position the simulator applied, x")
    stage_y_um: Any = array("<f8", "(n,)", "the stage position the simulator applied, y")
    stars_in_view: int = scalar(0, "stars whose image is on the sensor")


@message
class PointingAssessment(Message):
    """The loop's own estimate of its true pointing error over the last ``span_s`` (no
    ground truth): per axis, the standard deviation of the image position the stage left
    uncancelled, reconstructed from the stage's reports and the star field's window
    estimates (``seen_*``), and image motion faster than the sensor resolves, as
    configured (``unseen_arcsec``), added in quadrature (``sigma_*_self_arcsec``)."""

    span_s: float = scalar(0.0, "graph time the assessment covers")
    sigma_x_self_arcsec: float = scalar(0.0, "the estimated true pointing error along x")
    sigma_y_self_arcsec: float = scalar(0.0, "the estimated true pointing error along y")
    seen_x_arcsec: float = scalar(0.0, "the part reconstructed from stage and estimates, x")
    seen_y_arcsec: float = scalar(0.0, "the part reconstructed from stage and estimates, y")
    unseen_arcsec: float = scalar(0.0, "motion faster than the sensor resolves, per axis")
    assessed_fraction: float = scalar(0.0, "share of the span's stage reports assessed")
