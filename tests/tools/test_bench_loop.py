"""``ultrafine bench loop --quick`` runs end to end and reports every number (no thresholds)."""

from __future__ import annotations

import json
import math

import pytest

from ultrafine.tools.bench_loop import RATES, STAGES, TARGETS, main


def test_quick_bench_reports_positive_finite_latencies_and_shares(tmp_path, capsys):
    out = tmp_path / "loop.json"
    assert main(["--quick", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    m = data["measurements"]
    assert set(TARGETS) <= set(m)
    for name, value in m.items():
        assert isinstance(value, (int, float)), name
        assert math.isfinite(value) and value > 0, (name, value)
    for rate in RATES:
        p = rate.label
        assert m[f"{p}_median_ms"] <= m[f"{p}_p95_ms"] <= m[f"{p}_p99_ms"] <= m[f"{p}_max_ms"]
        # the stages are consecutive marks between the batcher's feed and the PID's publish
        assert sum(m[f"{p}_{s}_share"] for s in STAGES) == pytest.approx(1.0)
        assert sum(m[f"{p}_{s}_tail_share"] for s in STAGES) == pytest.approx(1.0)
        counts = data["counts"][p]
        assert 0 < counts["commands"] <= counts["windows"]
        assert counts["events_per_window_median"] > 0
        assert all(n > 0 for n in counts["engine"]["calls"].values())
    assert set(data["verdicts"].values()) <= {"ok", "MISSED", "-"}
    assert data["host"]["cpus"] and data["versions"]["python"]
    printed = capsys.readouterr().out
    assert all(label in printed for label, *_ in TARGETS.values())
    assert "engine cross-check" in printed
