"""A closed loop's defaults from its rate and its stage: the rule behind the ``auto`` vars of
``graphs/sim-closed-loop*.yaml`` (their ``derive:``), and warnings for values that cannot
work. docs/control.md ("Defaults by rate and stage") gives the measurements behind it.

* **Event window**: at least WINDOW_MS, and at least two loop periods. The paper's chain
  needs about 100 ms of events for a clean blob per star; a window of one period (tiling)
  left the 5 Hz loop at 3-6 arcsec where two periods (sliding) gave 1.2, and 200 ms beat
  100 ms at every rate from 10 to 1000 Hz (circle, 1e-8, seed 1).
* **Dither**: at most DITHER_UM, one turn per window (the window means are then free of
  it). Adaptive (``dither_adaptive``, ``dither.py``) it is on at every rate: it grows only
  while the estimates find too few stars (a still sky makes no events at all). Fixed, it is
  on from DITHER_FROM_HZ: a loop that fast holds the field so still that its stars fire
  less (100 Hz on the flexure with a 100 ms window: 2.55 arcsec without, 1.25 with).
* **Velocity feed-forward on perception v2** (``graphs/sim-closed-loop-v2.yaml``,
  :func:`v2_loop_vars`): all of the tracker's velocity on the stepper, half on the flexure.
  The flexure's moves reach the tracker through the sensor's lag and its own ringing: with
  all of it fed forward its 10-50 Hz loops rang (6.3 arcsec at 50 Hz, square, seed 6); the
  stepper did not ring at 5-500 Hz, and on the square its corners are followed the sooner
  (10 Hz, 1e-9, seeds 1-5: 2.1 / 2.2 arcsec against 4.2 / 4.8 with half).
* **The platform's jitter for the self-assessment** (``adcs_jitter_arcsec``): the simulated
  disturbance's specified jitter at ``noise``, per axis, as an ADCS's jitter specification
  or gyro would give it on orbit: a jitter redrawn every 10 ms is faster than the event
  sensor resolves, so the loop cannot see it (``self_assessment.py``).
"""

from __future__ import annotations

from ultrafine.blocks.sim.disturbance import paper_jitter_sigma_arcsec
from ultrafine.drivers.stage_models import FlexureParams, StepperParams
from ultrafine.runtime.loading.derive import AUTO, Derived

WINDOW_MS = 200.0  # the least event window
WINDOW_PERIODS = 2  # and at least this many loop periods
DITHER_FROM_HZ = 50.0  # loops at least this fast dither
DITHER_UM = 0.7  # 0.14 px at 4.86 um: 0.43 arcsec per axis of the residual
MIN_WINDOW_MS = 10.0  # shorter, the paper's detector found no stars (2 ms: none; 10 ms: ok)
VELOCITY_FEEDFORWARD = {"stepper": 1.0, "flexure": 0.5}  # perception v2's PID, by stage


def window_ms(loop_hz: float) -> float:
    """The event window for a loop of ``loop_hz``."""
    return max(WINDOW_MS, WINDOW_PERIODS * 1000.0 / loop_hz)


def closed_loop_vars(v: dict) -> Derived:
    """``window_ms``, ``dither_um`` and ``dither_hz`` from ``loop_hz`` and ``stage``, and
    ``adcs_jitter_arcsec`` from ``noise``, each only where left at auto (a value given is
    kept, and what follows from it follows it); warnings where the loop asks more than the
    stage or the events allow."""
    hz, stage = float(v["loop_hz"]), v["stage"]
    window = _given("window_ms", v.get("window_ms"), window_ms(hz))
    effective = window if window > 0 else 1000.0 / hz  # 0: one loop period (the Batcher)
    adaptive = bool(v.get("dither_adaptive", False))
    on = adaptive or hz >= DITHER_FROM_HZ
    dither = _given("dither_um", v.get("dither_um"), DITHER_UM if on else 0.0)
    dither_hz = _given("dither_hz", v.get("dither_hz"), 1000.0 / effective)
    warnings = stage_warnings(stage, hz)
    if effective < MIN_WINDOW_MS:
        warnings.append(f"an event window of {effective:g} ms is shorter than the "
                        f"{MIN_WINDOW_MS:g} ms the star detector needs at the default sky "
                        "(in 2 ms windows it found no stars): set window_ms to at least "
                        f"{MIN_WINDOW_MS:g}, or leave it at auto")  # fmt: skip
    jitter = round(paper_jitter_sigma_arcsec(float(v.get("noise", 0.0))), 6)
    values = {"window_ms": window, "dither_um": dither, "dither_hz": dither_hz,
              "adcs_jitter_arcsec": _given("adcs_jitter_arcsec", v.get("adcs_jitter_arcsec"),
                                           jitter)}  # fmt: skip
    return Derived(values, warnings)


def v2_loop_vars(v: dict) -> Derived:
    """``velocity_feedforward`` of perception v2's closed loop from ``stage``, where left at
    auto; the stage's warnings."""
    stage = v["stage"]
    ff = _given("velocity_feedforward", v.get("velocity_feedforward"),
                VELOCITY_FEEDFORWARD[stage])  # fmt: skip
    return Derived({"velocity_feedforward": ff}, stage_warnings(stage, float(v["loop_hz"])))


def stage_warnings(stage: str, loop_hz: float) -> list[str]:
    """Warnings for a loop faster than ``stage`` can follow (it runs, but the rate beyond
    the limit buys nothing)."""
    if stage == "flexure":
        resonance = FlexureParams().natural_hz
        if loop_hz > 2 * resonance:
            return [f"loop_hz {loop_hz:g} is above twice the flexure stage's {resonance:g} Hz "
                    "resonance (FlexureParams.natural_hz): its mechanics average "
                    "corrections that fast"]  # fmt: skip
    elif stage == "stepper":
        steps_hz = StepperParams().max_step_hz
        if loop_hz > steps_hz:
            return [f"loop_hz {loop_hz:g} is above the stepper's {steps_hz:g} steps a "
                    "second (StepperParams.max_step_hz): some periods make no step"]  # fmt: skip
    return []


def _given(name: str, value, derived: float) -> float:
    """``value`` as given, or ``derived`` where it was left at auto."""
    if value is None or value == AUTO:
        return derived
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number or {AUTO}, got {value!r}")
    return float(value)
