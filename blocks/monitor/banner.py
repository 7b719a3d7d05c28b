"""When the live view shows a banner: a hold, fault, lost or limit state anywhere (issue 9).

Each rule reads only what the messages carry (docs/faults.md): the tracker's state, the
filter's validity (invalid: the PID holds its last target, its ramp coasting, then
stopped), the stage's status flags, and how long ago the estimate and the stage were
last heard of.
"""

from __future__ import annotations

from ultrafine.blocks.messages.perception import FilterState, TranslationEstimate
from ultrafine.blocks.messages.stage import StageState
from ultrafine.drivers.stage_models import (
    STATUS_FAULT,
    STATUS_HOLD,
    STATUS_LIMIT_X,
    STATUS_LIMIT_Y,
    STATUS_MOVING,
    STATUS_RECENTRE,
)

STATUS_FLAGS = {
    STATUS_MOVING: "moving",
    STATUS_LIMIT_X: "limit x",
    STATUS_LIMIT_Y: "limit y",
    STATUS_FAULT: "fault",
    STATUS_HOLD: "hold",
    STATUS_RECENTRE: "recentre",
}


def status_flags(status: int) -> list[str]:
    """The names of the stage status bits that are set (a bit without a name: its value)."""
    names = [name for bit, name in STATUS_FLAGS.items() if status & bit]
    others = status & ~sum(STATUS_FLAGS)
    return names + [f"0x{1 << b:x}" for b in range(others.bit_length()) if others >> b & 1]


def banner(
    now_us: int,
    estimate: TranslationEstimate | None,
    state: FilterState | None,
    stage: StageState | None,
    *,
    stale_ms: float = 1000.0,
) -> list[dict[str, str]]:
    """The banner's lines, worst first: ``{"level": "fault" | "hold", "text": ...}``;
    empty when all is well (or nothing has been heard of yet)."""
    out: list[dict[str, str]] = []
    if stage is not None:
        if stage.status & STATUS_FAULT:
            out.append({"level": "fault", "text": "stage FAULT: the drive does not move"})
        limits = [
            a for a, bit in (("x", STATUS_LIMIT_X), ("y", STATUS_LIMIT_Y)) if stage.status & bit
        ]
        if limits:
            held = " and held there" if stage.status & STATUS_HOLD else ""
            out.append(
                {"level": "fault", "text": f"stage at its travel limit ({', '.join(limits)}){held}"}
            )
        elif stage.status & STATUS_HOLD:
            out.append({"level": "hold", "text": "stage HOLD: set-point held"})
        if stage.status & STATUS_RECENTRE:
            out.append({"level": "hold", "text": "stage asks for a re-centre (attitude offload)"})
        age_ms = (now_us - stage.t_us) / 1000
        if age_ms > stale_ms:
            out.append({"level": "fault", "text": f"no stage state for {age_ms:.0f} ms"})
    if estimate is not None and estimate.state == "lost":
        out.append({"level": "fault", "text": "tracker LOST: no stars matched"})
    if state is not None:
        tracking = estimate is None or estimate.state != "acquiring"
        if not state.valid and tracking:
            out.append({"level": "hold", "text": "PID HOLD: no valid estimate, last target held"})
        age_ms = (now_us - state.t_end_us) / 1000
        if age_ms > stale_ms:
            out.append({"level": "fault", "text": f"no estimate for {age_ms:.0f} ms"})
    return out
