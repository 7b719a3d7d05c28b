"""``ultrafine bench sim --quick`` runs end to end and reports every number (no thresholds)."""

from __future__ import annotations

import json
import math

from ultrafine.tools.bench_sim import TARGETS, main


def test_quick_bench_reports_positive_finite_numbers(tmp_path, capsys):
    out = tmp_path / "b.json"
    assert main(["--quick", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    measurements = data["measurements"]
    assert set(measurements) == set(TARGETS)
    numbers = list(measurements.items())
    for table, rows in data["scaling"].items():
        assert rows, table
        numbers += [(f"{table}.{k}", v) for row in rows for k, v in row.items()]
    for name, value in numbers:
        assert isinstance(value, (int, float)), name
        assert math.isfinite(value) and value > 0, (name, value)
    assert set(data["verdicts"].values()) <= {"ok", "MISSED", "-"}
    assert data["host"]["cpus"] and data["versions"]["python"]
    printed = capsys.readouterr().out
    assert all(label in printed for label, *_ in TARGETS.values())
