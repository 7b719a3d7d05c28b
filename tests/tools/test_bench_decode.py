"""The decode benchmark runs, counts every event, and writes its JSON (quick mode)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ultrafine.blocks.io.reader import read_all
from ultrafine.blocks.io.writers import write_events
from ultrafine.runtime.cli import main as cli_main
from ultrafine.tools import bench_decode


def test_synthetic_stream_round_trips(tmp_path):
    ev = bench_decode.synthetic_events(20_000, seed=1)
    assert np.all(np.diff(ev["t"]) >= 0) and ev["x"].max() < 1280
    write_events(tmp_path / "s.raw", ev, 1280, 720)
    assert np.array_equal(read_all(tmp_path / "s.raw"), ev)


def test_bench_decode_quick(tmp_path, capsys):
    if not bench_decode.REAL.exists():
        pytest.skip("fixture not present")
    out = tmp_path / "b.json"
    assert cli_main(["bench", "decode", "--quick", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ultrafine     real" in text and "ultrafine     synthetic" in text
    data = json.loads(out.read_text())
    m = data["measurements"]
    assert m["ultrafine_real_mev_s"] > 0 and m["ultrafine_synthetic_mev_s"] > 0
    events = data["details"]["events"]
    assert events["ultrafine_synthetic"] == 500_000
    # 219,596 events per copy of the fixture's data, repeated to fill 4 MiB.
    assert events["ultrafine_real"] % 219_596 == 0
    for name in ("expelliarmus", "evlib"):
        assert name in data["details"]["not_installed"] or f"{name}_real_mev_s" in m
    assert set(data["verdicts"]) == set(bench_decode.TARGETS)
