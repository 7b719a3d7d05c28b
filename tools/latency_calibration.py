"""``ultrafine calibrate latency RUN...``: how much later than their stamps the estimates
are, from runs of a known motion that changes velocity (the square or the circle).

An event pixel in the dark is slow, so a tracker's estimate trails the star by the
sensor's lag as that tracker weighs its events; the tracker stamps each estimate
``latency_ms`` early to make up for it (docs/perception.md#latency-calibration). A wrong
value leaves an error that follows the velocity: ``error = c - v * lag``, a constant ``c``
per axis (the map origin's) and ``lag`` the stamps' remaining lateness. This fits ``lag``
to each run's ``trajectory.csv`` (``t_us,est_x_px,est_y_px,true_x_px,true_y_px``, what
OpenLoopEvaluation writes) by least squares and prints it with the latency to use:
the run's own ``latency_ms`` (read from its ``run.json``, or ``--latency-ms``) plus the
median lag. Calibrate on other seeds than the ones you score on.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

MIN_SPEED_SPREAD_PX_S = 0.5  # the velocity must change by this much, or lag and offset blur


class CalibrationError(ValueError):
    """A run that cannot give the lag (no file, no truth, a motion of constant velocity)."""


def fit_lag(t_us: np.ndarray, est: np.ndarray, true: np.ndarray) -> tuple[float, float]:
    """The stamps' lateness (ms; > 0: the estimates trail) and the RMS error left (px)
    after the fit, from estimates and truth (n x 2 px) at times ``t_us``."""
    t = t_us / 1e6
    v = np.column_stack([np.gradient(true[:, 0], t), np.gradient(true[:, 1], t)])
    if max(np.ptp(v[:, 0]), np.ptp(v[:, 1])) < MIN_SPEED_SPREAD_PX_S:
        raise CalibrationError("the motion has a constant velocity: a lag looks like the "
                               "map origin's offset there; use a square or a circle")  # fmt: skip
    n = len(t)
    a = np.zeros((2 * n, 3))
    a[:n, 0] = a[n:, 1] = 1.0
    a[:n, 2], a[n:, 2] = -v[:, 0], -v[:, 1]
    b = np.concatenate([est[:, 0] - true[:, 0], est[:, 1] - true[:, 1]])
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    left = (b - a @ sol).reshape(2, n)
    return float(sol[2] * 1000), float(np.sqrt((left**2).sum(axis=0).mean()))


def read_run(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A run folder's (or a CSV's) estimates with truth: times, estimates, truth."""
    csv = path / "trajectory.csv" if path.is_dir() else path
    if not csv.is_file():
        raise CalibrationError(f"{csv}: no such file (a run folder with trajectory.csv)")
    try:
        rows = np.genfromtxt(csv, delimiter=",", names=True)
    except ValueError as exc:
        raise CalibrationError(f"{csv}: not a trajectory CSV ({exc})") from exc
    need = ("t_us", "est_x_px", "est_y_px", "true_x_px", "true_y_px")
    if rows.dtype.names is None or any(c not in rows.dtype.names for c in need):
        raise CalibrationError(f"{csv}: expected the columns {','.join(need)}")
    rows = np.atleast_1d(rows)
    ok = np.isfinite(rows["true_x_px"]) & np.isfinite(rows["est_x_px"])
    if ok.sum() < 10:
        raise CalibrationError(f"{csv}: fewer than 10 estimates with truth")
    r = rows[ok]
    est = np.column_stack([r["est_x_px"], r["est_y_px"]])
    return r["t_us"], est, np.column_stack([r["true_x_px"], r["true_y_px"]])


def run_latency_ms(path: Path) -> float | None:
    """The ``latency_ms`` the run's tracker was given (its run.json), if it says."""
    meta = (path if path.is_dir() else path.parent) / "run.json"
    try:
        blocks = json.loads(meta.read_text())["graph"]["blocks"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    for b in blocks if isinstance(blocks, list) else []:
        params = b.get("params") or {}
        if "latency_ms" in params:
            return float(params["latency_ms"])
    return None


def main(argv: list[str]) -> int:
    """Entry point of ``ultrafine calibrate latency``; 2 on bad input, else 0."""
    parser = argparse.ArgumentParser(prog="ultrafine calibrate latency", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="run folders (or their trajectory.csv)")
    parser.add_argument("--latency-ms", type=float, help="the runs' latency_ms (else run.json)")
    args = parser.parse_args(argv)
    lags, given = [], set()
    try:
        for run in map(Path, args.runs):
            lag, left = fit_lag(*read_run(run))
            lags.append(lag)
            given.add(args.latency_ms if args.latency_ms is not None else run_latency_ms(run))
            print(f"{run}: the estimates trail their stamps by {lag:+.1f} ms "
                  f"(error left after the fit {left:.3f} px RMS)")  # fmt: skip
    except CalibrationError as exc:
        print(f"ultrafine: {exc}", file=sys.stderr)
        return 2
    lag = float(np.median(lags))
    print(f"median over {len(lags)} runs: {lag:+.1f} ms (spread {min(lags):+.1f} .. "
          f"{max(lags):+.1f})")  # fmt: skip
    if len(given) == 1 and None not in given:
        print(f"latency_ms to use: {given.pop() + lag:.1f}")
    else:
        print(f"latency_ms to use: the runs' own plus {lag:.1f} (give --latency-ms to say it)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
