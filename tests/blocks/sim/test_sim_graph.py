"""graphs/sim-events.yaml from the command line, and the simulator's validation errors."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from ultrafine.runtime.loading.loader import GraphError, load_graph

CLI = [sys.executable, "-m", "ultrafine.tools.cli"]


def test_sim_events_reports_its_metrics(tmp_path, repo):
    out = tmp_path / "run"
    result = subprocess.run(
        CLI
        + [
            "run",
            str(repo / "graphs/sim-events.yaml"),
            "--set",
            "duration_s=2",
            "--set",
            "trajectory=square",
            "--out",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["stars_in_view"] >= 3
    # windows of 40 ms (25 Hz packets) end at each tick: [0, 40 ms) .. [1.92 s, 1.96 s)
    assert m["events"] == pytest.approx(m["event_rate_hz"] * 1.96, rel=1e-9)
    # noise: 921,600 px x (0.03 + 0.05) Hz + 10 hot pixels x 100 Hz
    assert m["noise_event_rate_hz"] == pytest.approx(921_600 * 0.08 + 1000, rel=0.02)
    assert m["event_rate_hz"] > m["noise_event_rate_hz"]


def test_physically_meaningless_parameters_fail_validation(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text(
        textwrap.dedent("""\
        blocks:
          - name: cam
            type: EventCameraSim
            params: {pitch_um: -4.86, contrast_on: 0, refractory_us: -1, catalog: nowhere/tyc2.dat}
        """)
    )
    with pytest.raises(GraphError) as info:
        load_graph(path)
    text = str(info.value)
    assert "parameter 'pitch_um': -4.86 um must be greater than 0 um" in text
    assert "parameter 'contrast_on': 0.0 must be greater than 0" in text
    assert "parameter 'refractory_us': -1.0 us is below the minimum 0 us" in text


def test_missing_catalogue_names_path_and_format(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text(
        "blocks:\n  - {name: cam, type: EventCameraSim, params: {catalog: nowhere/tyc2.dat}}\n"
    )
    with pytest.raises(
        GraphError,
        match=r"g\.yaml:2: block 'cam': catalog 'nowhere/tyc2\.dat': "
        r"no such file \(expected a Tycho-2 catalogue, CDS I/259 tyc2\.dat\)",
    ):
        load_graph(path)
