"""The decode benchmark runs, counts every event, and writes its JSON (quick mode)."""

from __future__ import annotations

import json

import numpy as np
from event_fixtures import EVENTS, need

from ultrafine.drivers.eventfiles import evt3
from ultrafine.drivers.eventfiles.reader import read_all
from ultrafine.drivers.eventfiles.writers import write_events
from ultrafine.tools import bench_decode
from ultrafine.tools.cli import main as cli_main


def test_synthetic_stream_round_trips(tmp_path):
    ev = bench_decode.synthetic_events(20_000, seed=1)
    assert np.all(np.diff(ev["t"]) >= 0) and ev["x"].max() < 1280
    write_events(tmp_path / "s.raw", ev, 1280, 720)
    assert np.array_equal(read_all(tmp_path / "s.raw"), ev)


def test_bench_decode_quick(tmp_path, capsys):
    need(EVENTS / bench_decode.REAL.name)
    need(bench_decode.REAL)  # the file the bench reads (the same one, unless overridden)
    out = tmp_path / "b.json"
    assert cli_main(["bench", "decode", "--quick", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ultrafine-numpy  real" in text and "ultrafine-numpy  synthetic" in text
    data = json.loads(out.read_text())
    m = data["measurements"]
    events = data["details"]["events"]
    backends = ["numpy"] + ([] if evt3.numba_backend() is None else ["numba"])
    for b in backends:
        assert m[f"ultrafine-{b}_real_mev_s"] > 0 and m[f"ultrafine-{b}_synthetic_mev_s"] > 0
        assert events[f"ultrafine-{b}_synthetic"] == 500_000
        # 219,596 events per copy of the fixture's data, repeated to fill 4 MiB.
        assert events[f"ultrafine-{b}_real"] % 219_596 == 0
        assert events[f"ultrafine-{b}_real"] == events["ultrafine-numpy_real"]
    if "numba" not in backends:
        assert "ultrafine-numba" in data["details"]["not_installed"]
    for name in ("expelliarmus", "evlib"):
        assert name in data["details"]["not_installed"] or f"{name}_real_mev_s" in m
    assert set(data["verdicts"]) >= {f"ultrafine-{b}_real_mev_s" for b in backends}
