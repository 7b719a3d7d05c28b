"""EventFileWriter: packets to a file that reads back event for event, truth to CSV."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.blocks.io.event_file_source import EventFileSource
from ultrafine.blocks.io.event_file_writer import EventFileWriter
from ultrafine.blocks.messages.events import EVENT_DTYPE, EventPacket
from ultrafine.blocks.messages.pointing import PointingTruth
from ultrafine.drivers.eventfiles.reader import open_events, read_all
from ultrafine.drivers.eventfiles.truth_csv import read_truth_csv
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.params import ParamError


def packets(n_packets=30, period_us=10_000, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n_packets):
        n = int(rng.integers(0, 2000))
        ev = np.zeros(n, EVENT_DTYPE)
        ev["t"] = np.sort(rng.integers(k * period_us, (k + 1) * period_us, n))
        ev["x"], ev["y"] = rng.integers(0, 1280, n), rng.integers(0, 720, n)
        ev["p"] = rng.integers(0, 2, n)
        out.append(
            EventPacket(
                t_us=(k + 1) * period_us,
                t_start_us=k * period_us,
                t_end_us=(k + 1) * period_us,
                events=ev,
            )
        )
    return out


def truth_msg(t0, t1, step=1000):
    t = np.arange(t0 + step, t1 + 1, step)
    x, nx = np.sin(t / 1e5), np.sin(t / 1e5) + 0.01
    return PointingTruth(
        t_us=t1,
        times_us=t,
        x_px=x,
        y_px=-x,
        nominal_x_px=nx,
        nominal_y_px=-nx,
        stage_x_um=0 * x,
        stage_y_um=0 * x,
    )


def record(tmp_path, params, pkts, truths=()):
    h = BlockHarness(EventFileWriter, params, name="writer", out_dir=tmp_path)
    for pkt, tr in zip(pkts, list(truths) + [None] * len(pkts), strict=False):
        h.feed("events", pkt)
        if tr is not None:
            h.feed("truth", tr, at_us=pkt.t_us)
    h.stop()
    return h


@pytest.mark.parametrize("name", ["events.raw", "events.npz"])
def test_packets_read_back_event_for_event(tmp_path, name):
    pkts = packets()
    h = record(tmp_path, {"path": name}, pkts)
    want = np.concatenate([p.events for p in pkts])
    got = read_all(tmp_path / name) if name.endswith(".raw") else np.load(tmp_path / name)
    if name.endswith(".npz"):
        got = np.rec.fromarrays([got[k] for k in ("x", "y", "p", "t")], dtype=EVENT_DTYPE)
    assert len(got) == len(want) == h.metrics["writer_events"]
    for k in ("x", "y", "p", "t"):
        assert np.array_equal(got[k], want[k])


def test_truth_rows_once_each_total_or_nominal_and_a_time_offset(tmp_path):
    pkts = packets(6)
    truths = [truth_msg(k * 10_000, (k + 1) * 10_000) for k in range(5)]
    truths.insert(2, truths[1])  # a repeated message writes no row twice
    params = {
        "path": "e.raw",
        "truth_csv": "t.csv",
        "truth_kind": "nominal",
        "t_offset_us": 7_000_000_000,
    }
    h = record(tmp_path, params, pkts, truths)
    t, x, y = read_truth_csv(tmp_path / "t.csv")
    assert h.metrics["writer_truth_rows"] == len(t) == 50
    assert np.array_equal(t, np.arange(1000, 50_001, 1000) + 7_000_000_000)
    assert np.allclose(x, np.sin((t - 7e9) / 1e5) + 0.01, atol=1e-6)
    assert np.allclose(y, -x, atol=1e-6)
    ev = read_all(tmp_path / "e.raw")
    assert ev["t"][0] >= 7_000_000_000  # past many 2**24 us loops, exactly
    assert np.array_equal(ev["t"] - 7_000_000_000, np.concatenate([p.events for p in pkts])["t"])


def test_the_source_plays_back_what_the_writer_wrote(tmp_path):
    pkts = packets(20)
    record(tmp_path, {"path": "e.raw"}, pkts)
    src = BlockHarness(EventFileSource, {"path": str(tmp_path / "e.raw")}, name="source")
    src.run_timers(300_000)
    got = np.concatenate([p.events for p in src.outputs["events"]])
    assert np.array_equal(got, np.concatenate([p.events for p in pkts]))


def test_geometry_comes_from_the_packets_and_an_idle_writer_leaves_a_valid_file(tmp_path):
    pkt = EventPacket(
        t_us=10, t_start_us=0, t_end_us=10, width=640, height=480, events=np.zeros(0, EVENT_DTYPE)
    )
    record(tmp_path, {"path": "a.raw"}, [pkt])
    assert (open_events(tmp_path / "a.raw").width, open_events(tmp_path / "a.raw").height) == (
        640,
        480,
    )
    record(tmp_path, {"path": "b.raw", "width_px": 320, "height_px": 320}, [])
    r = open_events(tmp_path / "b.raw")
    assert (r.width, r.height) == (320, 320) and len(read_all(tmp_path / "b.raw")) == 0


def test_an_unknown_suffix_is_a_parameter_error():
    with pytest.raises(ParamError, match=r"cannot write '\.dat' event files \(\.npz, \.raw can\)"):
        EventFileWriter.resolve_params({"path": "x.dat"})
