"""The state of the stage that moves the sensor package in the focal plane."""

from __future__ import annotations

from ultrafine.runtime.messages import Message, message, scalar


@message
class StageState(Message):
    """The stage's actual position at ``t_us``, in um along the sensor axes.

    A stage move of +d shifts the image by -d (NOTES.md). ``status`` carries the stage's
    flags (bit field defined by the stage blocks). ``vx_um_s``/``vy_um_s`` is the velocity
    at ``t_us`` where the stage measures it (a flexure stage moves continuously between its
    reports); 0 where it does not (a stepper's steps, a drive that reports position only).
    Version 2 added it.
    """

    VERSION = 2

    x_um: float = scalar(0.0, "actual position along the sensor's x axis")
    y_um: float = scalar(0.0, "actual position along the sensor's y axis")
    status: int = scalar(0, "flags: 1 moving, 2 x limit, 4 y limit, 8 fault, 16 hold, 32 recentre")
    vx_um_s: float = scalar(0.0, "velocity along x at t_us (0: not measured)")
    vy_um_s: float = scalar(0.0, "velocity along y at t_us (0: not measured)")


@message
class StageCommand(Message):
    """An absolute stage target in um along the sensor axes (never a relative move: a
    repeated command must not double the motion). ``seq`` increases by one per command.

    ``vx_um_s``/``vy_um_s`` is the target's velocity: between commands the target moves on
    as x + vx (t - t_us), so a stage follows a ramp smoothly instead of in steps; a stage
    or drive that cannot do this holds x, y (still absolute, still safe to repeat).

    ``ttl_ms`` is the command's time-to-live: it is dead at ``t_us + ttl_ms`` (graph
    time). A stage drops a command that arrives dead and holds when the last one it took
    runs out with no newer one (fault row 13, ``blocks/stage/command_ttl.py``); 0: it
    never expires. Version 3 added it.
    """

    VERSION = 3

    x_um: float = scalar(0.0, "absolute target along x")
    y_um: float = scalar(0.0, "absolute target along y")
    seq: int = scalar(0, "command number, +1 per command (1 after a controller's restart)")
    vx_um_s: float = scalar(0.0, "the target's velocity along x between commands")
    vy_um_s: float = scalar(0.0, "the target's velocity along y between commands")
    ttl_ms: float = scalar(0.0, "time to live from t_us; 0: never expires")


class CommandOrder:
    """Drops StageCommands that arrive out of order (a reordering or replaying link): a
    command older than the last one taken (``t_us``, then ``seq`` at the same time) would
    move the stage back to a stale target. A restarted controller's ``seq`` starts again
    at 1 but its ``t_us`` is newer, so it is taken. Duplicates are harmless (absolute
    targets) and are taken as they come."""

    def __init__(self) -> None:
        self.last_t_us: int | None = None
        self.last_seq = 0
        self.dropped = 0

    def take(self, cmd: StageCommand) -> bool:
        """True when ``cmd`` is not older than the last command taken (then it is recorded)."""
        if self.last_t_us is not None and (
            cmd.t_us < self.last_t_us
            or (cmd.t_us == self.last_t_us and 0 < cmd.seq < self.last_seq)
        ):
            self.dropped += 1
            return False
        self.last_t_us, self.last_seq = cmd.t_us, cmd.seq
        return True


@message
class StepGain(Message):
    """A stepping stage's step gain per axis, as estimated from the image (true motion
    over reported motion: 1 for a true stage, 0.8 when its steps are 20 % short or one in
    five is missed), within the estimator's bounds. ``out_of_bounds``: the raw estimate
    left them (the stage needs an operator), ``detected``: it is off 1 by more than the
    estimator's tolerance."""

    gain_x: float = scalar(1.0, "true motion over reported motion along x")
    gain_y: float = scalar(1.0, "true motion over reported motion along y")
    detected: bool = scalar(False, "the gain is off 1 by more than the tolerance")
    out_of_bounds: bool = scalar(False, "the raw estimate left the bounds")
    samples: int = scalar(0, "moves behind the estimate")
