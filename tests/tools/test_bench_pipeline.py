"""``ultrafine bench pipeline --quick`` runs end to end and reports every number (no thresholds)."""

from __future__ import annotations

import json
import math

import pytest

from ultrafine.tools.bench_pipeline import STAGES, TARGETS, main


def test_quick_bench_reports_positive_finite_numbers_and_shares(tmp_path, capsys):
    out = tmp_path / "b.json"
    assert main(["--quick", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    m = data["measurements"]
    assert set(TARGETS) <= set(m)
    for name, value in m.items():
        assert isinstance(value, (int, float)), name
        assert math.isfinite(value) and value > 0, (name, value)
    for stage in STAGES:
        for share in (m[f"{stage}_share"], m[f"{stage}_share_of_total"]):
            assert 0 < share <= 1, (stage, share)
    assert sum(m[f"{s}_share_of_total"] for s in STAGES) == pytest.approx(1.0)
    counts = data["counts"]
    assert counts["batches"] > 0 and counts["events_per_batch_median"] > 0
    assert set(data["verdicts"].values()) <= {"ok", "MISSED", "-"}
    assert data["host"]["cpus"] and data["versions"]["python"]
    printed = capsys.readouterr().out
    assert all(label in printed for label, *_ in TARGETS.values())
    assert "Jetson Nano" in printed and "median filter, OpenCV dense" in printed
