"""The realistic-exposure report: what it computes from run folders, and what it says."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ultrafine.tools import realistic_results as rr


def fake_run(folder, sigma_arcsec, wheel_arcsec, learnt_px):
    """A run folder as ``ultrafine run`` leaves it: a residual of noise plus a 47 Hz sine."""
    folder.mkdir()
    t = np.arange(0, 20.0, 0.001)
    rng = np.random.default_rng(0)
    ex = wheel_arcsec * np.sin(2 * math.pi * 47.0 * t) + rng.normal(0, sigma_arcsec, len(t))
    ey = rng.normal(0, sigma_arcsec, len(t))
    rows = np.column_stack([t * 1e6, ex, ey, ex * 0, ex * 0, ex * 0, ex * 0])
    head = "t_us,err_x_arcsec,err_y_arcsec,cmd_x_um,cmd_y_um,stage_x_um,stage_y_um"
    np.savetxt(folder / "residual.csv", rows, delimiter=",", header=head, comments="")
    kept = t >= 2.0
    metrics = {
        "sigma_x_arcsec": float(ex[kept].std()),
        "sigma_y_arcsec": float(ey[kept].std()),
        "rms_radial_arcsec": float(np.sqrt(np.mean(ex[kept] ** 2 + ey[kept] ** 2))),
        "harmonics_updates": 90.0,
        "harmonics_47hz_x_px": learnt_px,
        "harmonics_47hz_y_px": learnt_px,
    }
    (folder / "metrics.json").write_text(json.dumps(metrics))
    graph = {
        "blocks": [{"name": "evaluation", "params": {"settle_s": 2.0}}],
        "vars": {"wheel_47_arcsec": 2.0, "wheel_83_arcsec": 1.5, "wheel_118_arcsec": 1.0},
    }
    run = {"graph": graph, "graph_time_s": 20.0, "wall_s": 90.0}
    (folder / "run.json").write_text(json.dumps(run))
    return folder


def test_what_is_left_at_each_frequency_is_measured_from_the_residual(tmp_path):
    a = rr.analyse(fake_run(tmp_path / "with", 0.3, 0.25, 0.45))
    assert a["left_x"][1] == pytest.approx(0.25, abs=0.02)  # the 47 Hz sine left in x
    assert a["left_y"][1] < 0.02 and a["left_x"][0] < 0.02  # none in y, none at 5 Hz
    assert a["settle_s"] == 2.0 and len(a["stretches"]) == rr.STRETCHES
    assert all(
        s[2] == pytest.approx(math.hypot(0.3, 0.25 / math.sqrt(2)), rel=0.1) for s in a["stretches"]
    )


def test_the_report_compares_with_asteria_and_gives_the_learnt_harmonics(tmp_path):
    good = rr.analyse(fake_run(tmp_path / "with", 0.3, 0.0, 2.0 / rr.IFOV_ARCSEC))
    bad = rr.analyse(fake_run(tmp_path / "without", 0.3, 2.0, 0.0))
    text = rr.render(good, bad, "x.svg", "python -m ultrafine.tools.realistic_results")
    with_row = next(line for line in text.splitlines() if line.startswith("| with wheel"))
    without_row = next(line for line in text.splitlines() if line.startswith("| without"))
    assert with_row.endswith("| met |") and without_row.endswith("| **MISSED** |")
    header = next(line for line in text.splitlines() if line.startswith("| run |"))
    assert header.count("|") == with_row.count("|")
    assert "| 47 Hz | 2.0 | 2.000 | 2.000 |" in text
    assert "![error against time](x.svg)" in text and "ASTERIA" in text
