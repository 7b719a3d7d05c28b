"""`ultrafine calibrate latency`: the stamps' lateness from runs of a known motion."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ultrafine.tools.cli import main as cli
from ultrafine.tools.latency_calibration import CalibrationError, fit_lag, read_run


def square(t_s: np.ndarray) -> np.ndarray:
    """The paper's square at 17 px/s: 5 s a side (x, y, -x, -y)."""
    side, leg = 85.0, (t_s // 5.0).astype(int) % 4
    f = (t_s % 5.0) / 5.0 * side
    x = np.select([leg == 0, leg == 1, leg == 2], [f, side, side - f], 0.0)
    y = np.select([leg == 0, leg == 1, leg == 2], [0.0, f, side], side - f)
    return np.column_stack([x, y])


def write_run(folder, lag_ms: float, latency_ms: float, seed: int = 0) -> None:
    """A run folder as ``ultrafine run`` leaves it: estimates trailing the truth by
    ``lag_ms``, an origin offset and noise; the tracker's latency_ms in run.json."""
    rng = np.random.default_rng(seed)
    t_us = np.arange(500_000, 20_000_000, 100_000)
    true = square(t_us / 1e6)
    est = square((t_us - lag_ms * 1000) / 1e6) + [0.3, -0.2] + rng.normal(0, 0.05, true.shape)
    folder.mkdir()
    rows = np.column_stack([t_us, est, true])
    np.savetxt(folder / "trajectory.csv", rows, delimiter=",", comments="",
               header="t_us,est_x_px,est_y_px,true_x_px,true_y_px")  # fmt: skip
    graph = {"blocks": [{"name": "tracker", "params": {"latency_ms": latency_ms}}]}
    (folder / "run.json").write_text(json.dumps({"graph": graph}))


def test_the_lag_is_found_whatever_the_origin_offset(tmp_path):
    write_run(tmp_path / "a", 7.0, 35.0)
    lag, left = fit_lag(*read_run(tmp_path / "a"))
    assert lag == pytest.approx(7.0, abs=1.0) and left < 0.1


def test_the_command_prints_the_latency_to_use(tmp_path, capsys):
    for i, lag in enumerate((6.0, 7.0, 8.0)):
        write_run(tmp_path / f"r{i}", lag, 35.0, seed=i)
    assert cli(["calibrate", "latency", *(str(tmp_path / f"r{i}") for i in range(3))]) == 0
    out = capsys.readouterr().out
    assert "median over 3 runs: +" in out
    assert float(out.split("latency_ms to use: ")[1].split()[0]) == pytest.approx(42.0, abs=1.0)


def test_a_constant_velocity_cannot_give_the_lag():
    t_us = np.arange(0, 10_000_000, 100_000)
    true = np.column_stack([4.3 * t_us / 1e6, 0 * t_us])
    with pytest.raises(CalibrationError, match="constant velocity"):
        fit_lag(t_us, true - [0.1, 0.0], true)


def test_bad_runs_are_named(tmp_path, capsys):
    assert cli(["calibrate", "latency", str(tmp_path / "none")]) == 2
    assert "no such file" in capsys.readouterr().err
    (tmp_path / "bad.csv").write_text("t_us,x\n1,2\n")
    assert cli(["calibrate", "latency", str(tmp_path / "bad.csv")]) == 2
    assert "expected the columns" in capsys.readouterr().err
