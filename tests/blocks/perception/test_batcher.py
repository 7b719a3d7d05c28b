"""The batcher: windows, empty windows, late and duplicated events, event-count windows."""

from __future__ import annotations

import numpy as np
from events_util import events, packet

from ultrafine.blocks.perception.batcher import Batcher
from ultrafine.runtime.execution.harness import BlockHarness


def test_fixed_windows_including_empty_ones():
    h = BlockHarness(Batcher, {"window_ms": 10.0})
    h.feed("packets", packet(events([1, 2, 3], [1, 1, 1], [1_000, 12_000, 14_000]), 0, 20_000))
    h.feed("packets", packet(events([], [], []), 20_000, 40_000))
    batches = h.outputs["events"]
    assert [(b.t_start_us, b.t_end_us) for b in batches] == [
        (0, 10_000),
        (10_000, 20_000),
        (20_000, 30_000),
        (30_000, 40_000),
    ]
    assert [len(b.events) for b in batches] == [1, 2, 0, 0]
    f = h.outputs["frame"][1]
    assert list(f.x) == [2, 3] and list(f.count) == [1, 1]


def test_a_window_waits_for_the_packet_that_completes_it():
    h = BlockHarness(Batcher, {"window_ms": 10.0})
    h.feed("packets", packet(events([5], [5], [2_000]), 0, 5_000))
    assert h.outputs["events"] == []
    h.feed("packets", packet(events([6], [5], [7_000]), 5_000, 10_000))
    (b,) = h.outputs["events"]
    assert list(b.events["x"]) == [5, 6]


def test_late_and_duplicated_events_are_dropped_and_counted():
    h = BlockHarness(Batcher, {"window_ms": 10.0})
    h.feed("packets", packet(events([1], [1], [5_000]), 0, 10_000))
    # 3_000 belongs to a window already emitted; (4, 4, 12_000) comes twice; 15_000 before
    # 11_000 within the packet is only out of order, and is sorted
    late = events([9, 4, 4, 7, 8], [9, 4, 4, 7, 8], [3_000, 12_000, 12_000, 15_000, 11_000])
    h.feed("packets", packet(late, 10_000, 20_000))
    h.stop()
    b = h.outputs["events"][1]
    assert list(b.events["t"]) == [11_000, 12_000, 15_000]
    assert h.metrics["block_late_events"] == 1 and h.metrics["block_duplicate_events"] == 1


def test_event_count_windows():
    h = BlockHarness(Batcher, {"window_events": 3})
    ts = np.arange(0, 8_000, 1_000)
    h.feed("packets", packet(events(np.arange(8), np.zeros(8, int), ts), 0, 8_000))
    assert [len(b.events) for b in h.outputs["events"]] == [3, 3]
    assert h.outputs["events"][1].t_start_us == 3_000


def test_frame_counts_polarity_and_mean_time():
    h = BlockHarness(Batcher, {"window_ms": 10.0})
    ev = events([3, 3, 3, 4], [2, 2, 2, 2], [1_000, 2_000, 6_000, 3_000], [1, 0, 1, 0])
    h.feed("packets", packet(ev, 0, 10_000))
    f = h.outputs["frame"][0]
    i = list(zip(f.x, f.y, strict=True)).index((3, 2))
    assert f.count[i] == 3 and f.on_count[i] == 2 and f.t_mean_us[i] == 3_000
    assert f.to_dense()[2, 3] == 1 and f.to_dense().sum() == 2


def test_sliding_windows_overlap_and_count_each_duplicate_once():
    h = BlockHarness(Batcher, {"window_ms": 20.0, "window_hz": 200.0})  # 20 ms every 5 ms
    ts = [1_000, 6_000, 6_000, 11_000, 16_000, 21_000]
    h.feed("packets", packet(events([1, 2, 2, 3, 4, 5], [0] * 6, ts), 0, 25_000))
    h.stop()
    b = h.outputs["events"]
    assert [(w.t_start_us, w.t_end_us) for w in b] == [
        (0, 5_000),
        (0, 10_000),
        (0, 15_000),
        (0, 20_000),
        (5_000, 25_000),
    ]
    assert [len(w.events) for w in b] == [1, 2, 3, 4, 4]
    assert h.metrics["block_duplicate_events"] == 1


def test_the_compiled_packet_check_agrees_with_numpy(monkeypatch):
    """Packets with late events, duplicates (in order and out of it) and packets that start
    before the buffered events: the compiled check and the numpy path give the same windows
    and counts."""
    import ultrafine.blocks.perception.batcher as batcher_module

    assert batcher_module.packet_drops is not None  # numba is a core dependency

    rng = np.random.default_rng(5)
    packets = []
    for i in range(40):
        t0, t1 = i * 5_000, (i + 1) * 5_000
        n = int(rng.integers(0, 60))
        t = np.sort(rng.integers(t0 - 6_000, t1, n))  # some late, some before the buffer
        x, y = rng.integers(0, 4, n), rng.integers(0, 4, n)  # few pixels: duplicates
        ev = events(list(x), list(y), list(t))
        ev = np.sort(np.concatenate([ev, ev[:3]]), order="t", kind="stable")  # exact repeats
        if i % 7 == 3 and n > 2:
            ev = ev[::-1].copy()  # out of order within the packet
        packets.append(packet(ev, t0, t1))

    def windows(kernel):
        monkeypatch.setattr(batcher_module, "packet_drops", kernel)
        h = BlockHarness(Batcher, {"window_ms": 10.0, "window_hz": 200.0})
        for p in packets:
            h.feed("packets", p)
        h.stop()
        out = [(b.t_start_us, b.t_end_us, b.events.tobytes()) for b in h.outputs["events"]]
        return out, h.metrics

    compiled, numpy_path = windows(batcher_module.packet_drops), windows(None)
    assert compiled == numpy_path
    assert compiled[1]["block_late_events"] > 0 and compiled[1]["block_duplicate_events"] > 0


def test_strided_and_contiguous_packets_give_the_same_windows():
    # records are copied as bytes where both sides are contiguous, field by field where not
    ts = np.arange(0, 40_000, 500)
    ev = events(np.arange(ts.size) % 50, np.arange(ts.size) % 7, ts, np.arange(ts.size) % 2)
    got = []
    for view in (ev[::2].copy(), ev[::2]):
        h = BlockHarness(Batcher, {"window_ms": 10.0})
        h.feed("packets", packet(view, 0, 40_000))
        got.append([b.events.tolist() for b in h.outputs["events"]])
    assert got[0] == got[1] and sum(len(w) for w in got[0]) == ts.size // 2
