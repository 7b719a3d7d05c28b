"""EventFileSource: packets from real and written files, time base, speed, start/end, stop."""

from __future__ import annotations

import numpy as np
import pytest
from event_fixtures import EVENTS as FIXTURES
from event_fixtures import need

from ultrafine.blocks.io.event_file_source import EventFileSource
from ultrafine.blocks.messages.events import EVENT_DTYPE
from ultrafine.drivers.eventfiles.reader import read_all
from ultrafine.drivers.eventfiles.truth_csv import write_truth_csv
from ultrafine.drivers.eventfiles.writers import write_events
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.params import ParamError

PEDESTRIANS = FIXTURES / "evt3_pedestrians_head.raw"
GEN41 = FIXTURES / "evt3_gen41_sample.raw"


def play(params, until_us=None, limit=100_000):
    """Tick the source at its packet rate until it asks to stop; (harness, packets)."""
    h = BlockHarness(EventFileSource, params, name="source")
    period = 1e6 / h.block.packet_hz
    k = 0
    while h.context.stop_requested is None and k < limit:
        t = int(round(k * period))
        if until_us is not None and t >= until_us:
            break
        h.tick(at_us=t)
        k += 1
    h.stop()
    return h, h.outputs["events"]


def events_of(packets):
    return np.concatenate([p.events for p in packets]) if packets else np.zeros(0, EVENT_DTYPE)


def synthetic(path, t0_us, span_us, n=20_000, seed=0):
    rng = np.random.default_rng(seed)
    ev = np.zeros(n, EVENT_DTYPE)
    ev["t"] = np.sort(rng.integers(t0_us, t0_us + span_us, n))
    ev["x"], ev["y"], ev["p"] = (
        rng.integers(0, 1280, n),
        rng.integers(0, 720, n),
        rng.integers(0, 2, n),
    )
    write_events(path, ev, 1280, 720)
    return ev


@pytest.mark.parametrize("chunk_bytes", [64, 4096, 1 << 20])
def test_plays_a_real_recording_from_graph_time_zero(chunk_bytes):
    ref = read_all(need(GEN41))
    h, packets = play({"path": str(GEN41), "chunk_bytes": chunk_bytes, "packet_hz": 1000.0})
    assert h.context.stop_requested  # it stopped the graph at the end of the file
    offset = h.metrics["source_t_offset_us"]
    # the first event (11,718,656 us) rounded down to a whole 1 ms packet
    assert offset == 11_718_000
    got = events_of(packets)
    assert len(got) == len(ref) == h.metrics["events"] == 219_596
    assert np.array_equal(got["t"], ref["t"] - 11_718_000)
    assert np.array_equal(got[["x", "y", "p"]], ref[["x", "y", "p"]])
    for pkt in packets:  # each packet: its own window, sorted, the header's geometry
        assert (pkt.width, pkt.height) == (1280, 720)
        t = pkt.events["t"]
        assert pkt.t_end_us - pkt.t_start_us == 1000 and pkt.t_us == pkt.t_end_us
        assert np.all(np.diff(t) >= 0) and np.all((t >= pkt.t_start_us) & (t < pkt.t_end_us))
    # it asks to stop one tick after the last packet, so that packet flows downstream first
    assert packets[-1].t_end_us > got["t"][-1]


def test_start_and_end_are_file_times():
    ref = read_all(need(PEDESTRIANS))
    h, packets = play({"path": str(PEDESTRIANS), "start_s": 5.85, "end_s": 5.87})
    got = events_of(packets)
    inside = ref[(ref["t"] >= 5_850_000) & (ref["t"] < 5_870_000)]
    assert len(inside) > 1000 and h.metrics["source_t_offset_us"] == 5_850_000
    assert np.array_equal(np.sort(got["t"]), np.sort(inside["t"] - 5_850_000))
    assert h.context.stop_requested and packets[-1].t_end_us <= 30_000


def test_speed_divides_times_and_the_file_plays_faster(tmp_path):
    ev = synthetic(tmp_path / "a.raw", 0, 400_000)
    _, normal = play({"path": str(tmp_path / "a.raw")})
    _, fast = play({"path": str(tmp_path / "a.raw"), "speed": 4.0})
    assert len(events_of(fast)) == len(events_of(normal)) == len(ev)
    assert np.array_equal(events_of(fast)["t"], ev["t"] // 4)
    assert fast[-1].t_end_us <= 110_000 < normal[-1].t_end_us  # 0.4 s of file in 0.1 s


def test_a_gap_in_the_file_gives_empty_packets_not_a_stop(tmp_path):
    a = synthetic(tmp_path / "a.raw", 0, 50_000, seed=1)
    b = a.copy()
    b["t"] += 500_000
    write_events(tmp_path / "gap.raw", np.concatenate([a, b]), 1280, 720)
    h, packets = play({"path": str(tmp_path / "gap.raw")})
    assert len(events_of(packets)) == 2 * len(a)
    assert sum(len(p) == 0 for p in packets) >= 40  # 450 ms of silence in 10 ms packets


def test_truth_csv_is_restamped_and_covers_each_packet(tmp_path):
    synthetic(tmp_path / "a.raw", 5_800_000, 300_000)
    t = np.arange(5_700_000, 6_200_000, 7_000)
    write_truth_csv(tmp_path / "t.csv", t, 0.5 * (t - 5.8e6) / 1e3, np.ones(len(t)))
    h, packets = play({"path": str(tmp_path / "a.raw"), "truth_csv": str(tmp_path / "t.csv")})
    truth = h.outputs["truth"]
    times = np.concatenate([m.times_us for m in truth])
    assert np.all(np.diff(times) > 0)  # each sample once
    # the last sample before the start is kept (for interpolation), then every one after
    assert times[0] < 0 <= times[1] and np.all(np.diff(times[1:]) == 7_000)
    for m in truth:  # a sample at or after each packet's end: the window can be interpolated
        assert m.times_us[-1] >= m.t_us or m is truth[-1]
    x = np.concatenate([m.x_px for m in truth])
    assert np.allclose(x, 0.5 * (times + 5_800_000 - 5.8e6) / 1e3, atol=1e-6)


def test_a_missing_file_is_a_parameter_error_naming_it(tmp_path):
    with pytest.raises(ParamError, match=r"nothing\.raw: cannot open"):
        EventFileSource.resolve_params({"path": str(tmp_path / "nothing.raw")})
    (tmp_path / "junk.raw").write_bytes(b"\x00\x01garbage")
    with pytest.raises(ParamError, match=r"junk\.raw at byte 0: unknown format"):
        EventFileSource.resolve_params({"path": str(tmp_path / "junk.raw")})
    synthetic(tmp_path / "a.raw", 0, 1000, n=10)
    with pytest.raises(ParamError, match="end_s 1.0 must be after start_s 2.0"):
        EventFileSource.resolve_params({"path": str(tmp_path / "a.raw"), "start_s": 2, "end_s": 1})


def test_no_path_says_what_to_give():
    with pytest.raises(ParamError, match="'path' is required"):
        EventFileSource.resolve_params({})
    for blank in ("", "  ", None):
        with pytest.raises(ParamError, match="is required and was not given"):
            EventFileSource.resolve_params({"path": blank})


def test_a_truncated_file_fails_with_its_byte_offset(tmp_path):
    synthetic(tmp_path / "a.raw", 0, 100_000)
    data = (tmp_path / "a.raw").read_bytes()
    (tmp_path / "cut.raw").write_bytes(data[:-1])  # ends inside a 16-bit word
    with pytest.raises(ValueError, match=rf"cut\.raw at byte {len(data) - 2}: file ends inside"):
        play({"path": str(tmp_path / "cut.raw")})


def test_an_empty_file_plays_nothing_and_stops(tmp_path):
    write_events(tmp_path / "empty.raw", np.zeros(0, EVENT_DTYPE), 640, 480)
    h, packets = play({"path": str(tmp_path / "empty.raw")})
    assert h.context.stop_requested and h.metrics["events"] == 0
    assert len(packets) <= 1 and all((p.width, p.height) == (640, 480) for p in packets)
