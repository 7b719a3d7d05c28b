"""CameraSource: packets from dv-processing's reader of the recorded DVXplorer file (the
camera's stand-in), in virtual time through the harness and in real time through a graph."""

from __future__ import annotations

import json
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from event_fixtures import EVENTS, need

from ultrafine.blocks.io.camera_source import CameraSource
from ultrafine.drivers.eventfiles.aedat4 import open_aedat4
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.execution.runner import run_graph
from ultrafine.runtime.loading.loader import load_graph
from ultrafine.runtime.params import ParamError

DVX = EVENTS / "dvxplorer_sample.aedat4"
SPAN_US = 589_917  # first to last event of the recording


@pytest.fixture
def dvx() -> Path:
    pytest.importorskip("dv_processing")
    return need(DVX)


def test_packets_tile_graph_time_and_carry_every_event(dvx):
    h = BlockHarness(CameraSource, {"recording": str(dvx), "packet_hz": 200, "latency_ms": 2})
    h.run_timers(until_us=2_000_000)
    assert h.context.stop_requested  # the recording ended
    packets = h.outputs["events"]
    assert packets[0].t_start_us == 0 and (packets[0].width, packets[0].height) == (320, 240)
    for a, b in zip(packets, packets[1:], strict=False):
        assert b.t_start_us == a.t_end_us and b.t_us - a.t_us == 5000  # one per tick, no gap
    for p in packets:
        assert p.t_end_us == p.t_us - 2000
        assert np.all((p.events["t"] >= p.t_start_us) & (p.events["t"] < p.t_end_us))
    got = np.concatenate([p.events for p in packets])
    ref = np.concatenate(list(open_aedat4(dvx)))
    assert len(got) == len(ref) == 111_954
    shift = got["t"] - ref["t"]
    assert np.all(shift == shift[0])  # the sensor's times, moved once onto graph time
    assert got["t"][0] == packets[0].t_end_us - 1  # the first event lands in the first window
    # played in graph time: the last event comes out one recording span after the first
    last = next(p for p in reversed(packets) if len(p))
    assert last.t_end_us - packets[0].t_end_us == pytest.approx(SPAN_US, abs=5000)
    h.stop()
    assert h.metrics == {"block_events": 111_954, "block_late_events": 0}


def test_settings_for_another_driver_are_refused(dvx, tmp_path):
    settings = tmp_path / "cam.yaml"
    settings.write_text("driver: prophesee\n")
    params = {"recording": str(dvx), "settings": str(settings)}
    with pytest.raises(ParamError, match="is for driver 'prophesee'"):
        BlockHarness(CameraSource, params)
    with pytest.raises(ParamError, match="serial or recording"):
        BlockHarness(CameraSource, {"recording": str(dvx), "serial": "DXA00080"})


def test_real_time_graph_plays_the_recording_at_its_own_pace(dvx, tmp_path):
    graph = tmp_path / "camera.yaml"
    graph.write_text(
        textwrap.dedent(f"""\
        clock: realtime
        duration_s: 5.0
        blocks:
          - name: camera
            type: CameraSource
            params: {{driver: inivation, recording: {str(dvx)!r}, packet_hz: 100}}
          - {{name: batcher, type: Batcher, params: {{window_ms: 10}}}}
        connections:
          - {{from: camera.events, to: batcher.packets}}
        """)
    )
    wall0 = time.monotonic()
    outcome = run_graph(load_graph(graph), tmp_path / "run", quiet=True)
    wall_s = time.monotonic() - wall0
    assert outcome.exit_code == 0
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["camera_events"] == 111_954 and metrics["camera_late_events"] == 0
    assert metrics["batcher_late_events"] == 0
    assert 0.55 < outcome.run["graph_time_s"] < 1.5  # the recording's 0.59 s, not 5 s
    assert wall_s < 4.0
