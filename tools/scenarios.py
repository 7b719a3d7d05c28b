"""Test scenarios of our own (issue 16): families of recordings no tracker was tuned for.

``python -m ultrafine.tools.scenarios --out DIR [--seeds 1,2,3] [--duration-s 20]``
simulates each family at each seed through ``graphs/sim-record-events.yaml`` (EVT 3.0 plus
a truth CSV, as an outside user would record them) into ``DIR/<family>-s<seed>/``. The
family's free parameters are drawn from the seed, so each seed is another recording:

- ``steps``: attitude steps of 5-15 px in a random direction, each within 10 ms, every
  few seconds, sub-pixel jitter between them;
- ``slews``: slews at 50-150 px/s for 0.5-2 s between holds of 1-3 s, sub-pixel jitter;
- ``harmonics``: a sum of 3 sinusoids of 20-120 Hz, 0.5-2 px each, on the circle;
- ``faint``: magnitude limit 8.6-9 (3-6 stars), background noise 0.5-2 Hz per pixel, on
  the circle.

Families beyond the issue's (``--families``; not recorded by default), motions and fields
the defaults were not tuned on:

- ``sway``: two sinusoids of 2-4 Hz (6-12 px) and 6-9 Hz (2-4 px): up to 300 px/s;
- ``drift``: a steady drift of 20-60 px/s in a random direction;
- ``mixed``: attitude steps of 4-12 px every 2-4 s on top of slews of 30-120 px/s;
- ``dense``: magnitude limit 10.5-11 (a crowded field), on the circle;
- ``noisy``: background noise 2-4 Hz per pixel with the default stars, on the square;
- ``faintsteps``: the ``steps`` family in a faint field (magnitude 8.7-9, 1-1.5 Hz noise).

Then score any of them with ``ultrafine bench replay DIR/F/events.raw --truth
DIR/F/truth.csv`` (10 ms windows by default).
"""

from __future__ import annotations

import argparse
from importlib import resources
from pathlib import Path

import numpy as np

PX_ARCSEC = 4.219  # NOTES.md: one pixel of the default optics
FAMILIES = ("steps", "slews", "harmonics", "faint")
MORE_FAMILIES = ("sway", "drift", "mixed", "dense", "noisy", "faintsteps")


def scenario(family: str, seed: int) -> dict:
    """The graph overrides (vars and block params) of one family at one seed."""
    known = FAMILIES + MORE_FAMILIES
    if family not in known:
        raise ValueError(f"unknown family {family!r} (known: {', '.join(known)})")
    rng = np.random.default_rng([16, known.index(family), seed])
    sets: dict = {"seed": seed}
    if family in MORE_FAMILIES:
        return sets | _more(family, rng)
    if family == "steps":
        sets |= {"trajectory": "none", "noise": 1e-8, "pointing.components": [_steps(rng)]}
    elif family == "slews":
        sets |= {"trajectory": "none", "noise": 1e-8, "pointing.components": [
            {"kind": "slews", "speed_min_arcsec_s": 50 * PX_ARCSEC,
             "speed_max_arcsec_s": 150 * PX_ARCSEC}]}  # fmt: skip
    elif family == "harmonics":
        sets |= {"trajectory": "circle", "noise": 0.0, "pointing.components": [
            {"kind": "sine", "freq_hz": float(rng.uniform(20, 120)),
             "amplitude_x_arcsec": float(rng.uniform(0.5, 2) * PX_ARCSEC),
             "amplitude_y_arcsec": float(rng.uniform(0.5, 2) * PX_ARCSEC),
             "phase_x_deg": float(rng.uniform(0, 360)), "phase_y_deg": float(rng.uniform(0, 360))}
            for _ in range(3)]}  # fmt: skip
    elif family == "faint":
        noise_hz = float(rng.uniform(0.5, 2.0))
        # 8.6 .. 9: the default boresight has 3 stars at 8.6 (fewer than 3: no field at all)
        sets |= {"trajectory": "circle", "noise": 1e-8, "mag_limit": float(rng.uniform(8.6, 9.0)),
                 "shot_rate_hz": noise_hz / 2, "leak_rate_hz": noise_hz / 2}  # fmt: skip
    return sets


def _steps(rng: np.random.Generator, min_px: float = 5, max_px: float = 15) -> dict:
    return {"kind": "attitude_steps", "every_s": float(rng.uniform(2.0, 4.0)),
            "min_arcsec": min_px * PX_ARCSEC, "max_arcsec": max_px * PX_ARCSEC,
            "rise_ms": 10.0, "first_s": float(rng.uniform(1.0, 2.0))}  # fmt: skip


def _sine(f_hz: float, ax_px: float, ay_px: float, rng: np.random.Generator) -> dict:
    return {"kind": "sine", "freq_hz": f_hz, "amplitude_x_arcsec": ax_px * PX_ARCSEC,
            "amplitude_y_arcsec": ay_px * PX_ARCSEC, "phase_x_deg": float(rng.uniform(0, 360)),
            "phase_y_deg": float(rng.uniform(0, 360))}  # fmt: skip


def _more(family: str, rng: np.random.Generator) -> dict:
    """The overrides of the families beyond the issue's (see the module's docstring)."""
    u = rng.uniform
    if family == "sway":
        return {"trajectory": "none", "noise": 1e-9, "pointing.components": [
            _sine(float(u(2, 4)), float(u(6, 12)), float(u(6, 12)), rng),
            _sine(float(u(6, 9)), float(u(2, 4)), float(u(2, 4)), rng)]}  # fmt: skip
    if family == "drift":
        return {"trajectory": "none", "noise": 1e-8, "pointing.components": [
            {"kind": "linear", "speed_arcsec_s": float(u(20, 60)) * PX_ARCSEC,
             "angle_deg": float(u(0, 360))}]}  # fmt: skip
    if family == "mixed":
        return {"trajectory": "none", "noise": 1e-8, "pointing.components": [
            _steps(rng, 4, 12), {"kind": "slews", "speed_min_arcsec_s": 30 * PX_ARCSEC,
                                 "speed_max_arcsec_s": 120 * PX_ARCSEC}]}  # fmt: skip
    if family == "dense":
        return {"trajectory": "circle", "noise": 1e-8, "mag_limit": float(u(10.5, 11.0))}
    if family == "noisy":
        noise_hz = float(u(2.0, 4.0))
        return {"trajectory": "square", "noise": 1e-8, "shot_rate_hz": noise_hz / 2,
                "leak_rate_hz": noise_hz / 2}  # fmt: skip
    noise_hz = float(u(1.0, 1.5))  # faintsteps
    return {"trajectory": "none", "noise": 1e-8, "pointing.components": [_steps(rng)],
            "mag_limit": float(u(8.7, 9.0)), "shot_rate_hz": noise_hz / 2,
            "leak_rate_hz": noise_hz / 2}  # fmt: skip


def record(family: str, seed: int, out: Path, duration_s: float) -> Path:
    """Simulate one scenario into ``out/<family>-s<seed>/`` (events.raw, truth.csv)."""
    from ultrafine.runtime.execution.runner import run_graph
    from ultrafine.runtime.loading.loader import load_graph

    folder = out / f"{family}-s{seed}"
    graph_path = resources.files("ultrafine.graphs") / "sim-record-events.yaml"
    sets = {**scenario(family, seed), "duration_s": duration_s}
    graph = load_graph(str(graph_path), sets)
    outcome = run_graph(graph, folder, quiet=True)
    if outcome.exit_code:
        raise RuntimeError(f"{folder}: the simulation failed: {outcome.run['problems']}")
    return folder


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m ultrafine.tools.scenarios", description=__doc__
    )
    parser.add_argument("--out", required=True, help="folder for the recordings")
    parser.add_argument("--seeds", default="1,2,3", help="comma-separated seeds (1,2,3)")
    parser.add_argument("--families", default=",".join(FAMILIES),
                        help=f"which families ({','.join(FAMILIES)}; also: "
                        f"{','.join(MORE_FAMILIES)})")  # fmt: skip
    parser.add_argument("--duration-s", type=float, default=20.0, help="length of each (20 s)")
    args = parser.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",") if s]
    for family in [f for f in args.families.split(",") if f]:
        for seed in seeds:
            print(record(family, seed, Path(args.out), args.duration_s))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
