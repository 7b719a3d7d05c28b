"""Delay and loss on the link between the two hosts, without netem (tests/helpers/impaired_link.py).

The two hosts' zenoh endpoints sit on a TUN relay between their namespaces that adds a
fixed delay each way and drops packets at random (real IP packets: the kernel's TCP under
zenoh retransmits). The split graph runs 2 s clean (from the probe's first sample), 4.5 s
with 20 ms each way and 5 % loss, then 2.5 s clean again, and is then stopped. A probe
session on the desktop reads the same sent-time attachment as run.json ``links`` per
sample, so each phase has its own p50/p99: the latency rises by about the added delay,
samples late past ``max_age_ms`` are dropped and counted on the ``latest`` edge and never
reach the block, and once the impairment is removed the latency is back to the clean
figures within the measured recovery time. Rates are compared with the same run's clean
phase, never with the source's nominal 200 Hz.
"""

from __future__ import annotations

import json
import os
import signal
import statistics
import subprocess
import sys
import time

import pytest
from impaired_link import ImpairedLink
from netns import TWO_HOSTS_GRAPH, TwoHosts, graph_t0_ns, longest_gap_s, stop

from ultrafine.runtime.recording.read import read_messages

pytestmark = pytest.mark.slow
FRESH = TWO_HOSTS_GRAPH.replace(
    "- {from: gain.out, to: stats.inp}",
    "- {from: gain.out, to: stats.inp, policy: latest, max_age_ms: 50}",
)
LONG_S, DELAY_MS, LOSS = 300.0, 20.0, 0.05  # graph time asked for: the runs are stopped
CLEAN_S, IMPAIRED_S, AFTER_S = 2.0, 4.5, 2.5  # from the first sample the probe sees

#: Subscribes to gain.out at the desktop's gateway: (receipt wall ns, sent wall ns) per
#: sample. Says "probing" at its first sample; writes them all when its stdin closes.
PROBE = """
import json, sys, threading, time
from ultrafine.runtime.transport import ZenohTransport
endpoint, key, out = sys.argv[1], sys.argv[2], sys.argv[3]
got, lock, first = [], threading.Lock(), threading.Event()
def take(payload, sent):
    with lock:
        got.append((time.time_ns(), sent[0]))
    first.set()
t = ZenohTransport([], [endpoint], mode="client")
t.subscribe(key, take, with_sent=True)
first.wait()
print("probing", flush=True)
sys.stdin.read()
with lock:
    json.dump(got, open(out, "w"))
t.close()
"""


@pytest.fixture
def link():
    hosts = TwoHosts()
    try:
        if not hosts.real:
            pytest.skip(f"no network namespaces here ({hosts.why_not}): no link to impair")
        if not os.path.exists("/dev/net/tun"):
            pytest.skip("no /dev/net/tun: the impairing relay needs TUN devices")
        relay = ImpairedLink(hosts.ns["jetson"], hosts.ns["desktop"], tag=hosts.pair.ns[0][:-1])
        yield hosts, relay
        relay.close()
    finally:
        hosts.close()


def _quantile(values: list[float], q: float) -> float:
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))]


def _recovery_s(after: list[tuple[float, float]], bound_ms: float, window_s=0.25) -> float:
    """The end of the last window (after the impairment) whose median latency is over bound:
    0 if none is (one late sample on a shared machine is jitter, not the link)."""
    windows: dict[int, list[float]] = {}
    for t, ms in after:
        windows.setdefault(int(t / window_s), []).append(ms)
    late = [i for i, w in windows.items() if statistics.median(w) > bound_ms]
    return (max(late) + 1) * window_s if late else 0.0


def test_delay_and_loss_raise_latency_stale_is_dropped_and_the_loop_recovers(link, tmp_path):
    hosts, relay = link
    graph = tmp_path / "fresh.yaml"
    graph.write_text(FRESH)
    sets = ["--set", f"jetson_ip={relay.ip[0]}", "--set", f"desktop_ip={relay.ip[1]}",
            "--set", "jetson_port=7447", "--set", "desktop_port=7447",
            "--set", f"duration_s={LONG_S}", "--set", "lease_ms=3000"]  # fmt: skip
    procs = {}
    for host in ("jetson", "desktop"):
        args = ["run", str(graph), "--host", host, "--out", str(tmp_path / host), "--quiet"]
        extra = ["--record", "gain.out"] if host == "jetson" else []
        procs[host] = hosts.start(host, args + sets + extra, tmp_path / f"{host}.log")
    probe_out = tmp_path / "probe.json"
    probe = None
    try:
        t0 = graph_t0_ns(tmp_path / "jetson.log", procs["jetson"], 120)
        probe = subprocess.Popen(
            hosts.prefix("desktop") + [sys.executable, "-c", PROBE, f"tcp/{relay.ip[1]}:7447",
             "ultrafine/two-hosts/gain/out", str(probe_out)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
        )  # fmt: skip
        assert probe.stdout.readline().strip() == "probing"  # samples flow: the clean phase
        time.sleep(CLEAN_S)  # the phases are the test's input: set times, clean then impaired
        t_on = time.time_ns()
        relay.set(DELAY_MS, LOSS)
        time.sleep(IMPAIRED_S)
        relay.set(0, 0)
        t_off = time.time_ns()
        time.sleep(AFTER_S)
        counts = relay.stats()
        probe.stdin.close()
        assert probe.wait(timeout=30) == 0
        for host, proc in procs.items():
            assert stop(proc, signal.SIGINT, 30) == 0, (tmp_path / f"{host}.log").read_text()
    finally:
        if probe is not None and probe.poll() is None:
            probe.kill()
        for proc in procs.values():
            stop(proc)
    runs = {h: json.loads((tmp_path / h / "run.json").read_text()) for h in procs}
    samples = json.loads(probe_out.read_text())  # (receipt, sent) wall ns, same kernel clock
    lat = [((r - t_on) / 1e9, (r - s) / 1e6) for r, s in samples]
    clean = [ms for t, ms in lat if -CLEAN_S + 0.5 < t < 0]
    impaired = [ms for t, ms in lat if 0.5 < t < IMPAIRED_S]
    off_s = (t_off - t_on) / 1e9
    after = [(t - off_s, ms) for t, ms in lat if t > off_s]  # seconds since it ended
    bound = statistics.median(clean) + DELAY_MS / 2  # back to within half the added delay
    recovery_s = _recovery_s(after, bound)
    edge = runs["desktop"]["edges"]["gain.out -> stats.inp"]
    whole = runs["desktop"]["links"]["gain.out @ desktop"]
    print(f"\nimpaired link ({DELAY_MS:g} ms each way, {LOSS:.0%} loss; relay {counts}):\n"
          f"  clean    p50 {statistics.median(clean):.2f} ms, p99 {_quantile(clean, 0.99):.2f} ms\n"
          f"  impaired p50 {statistics.median(impaired):.2f} ms, "
          f"p99 {_quantile(impaired, 0.99):.2f} ms, max {max(impaired):.0f} ms\n"
          f"  run.json links (whole run): p50 {whole['p50_ms']:.2f} ms, p99 {whole['p99_ms']:.2f}"
          f" ms, max {whole['max_ms']:.0f} ms, lost {whole['lost']}\n"
          f"  edge {edge}\n  recovered {recovery_s * 1e3:.0f} ms after the impairment "
          f"ended (median per 0.25 s back under {bound:.1f} ms)")  # fmt: skip
    assert counts["forwarded"] > 1000 and counts["dropped"] > 10, counts  # traffic went through
    # enough samples for the medians (at 200 Hz: 300 and 800; fewer where ticks were skipped)
    assert len(clean) > 50 and len(impaired) > 100, (len(clean), len(impaired))
    rise = statistics.median(impaired) - statistics.median(clean)
    assert 0.75 * DELAY_MS < rise < 2.5 * DELAY_MS, rise  # about the added (one-way) delay
    assert _quantile(impaired, 0.99) > DELAY_MS + 10  # retransmissions of the lost packets
    assert whole["p99_ms"] > DELAY_MS and whole["max_ms"] > 50
    assert edge["stale"] > 0  # late past max_age_ms: dropped and counted
    metrics = json.loads((tmp_path / "desktop" / "metrics.json").read_text())
    assert metrics["out_count"] == edge["delivered"]  # the stale ones never reached stats
    assert recovery_s < 1.0, f"latency still high {recovery_s:.2f} s after the impairment"
    tail = [t for t, _ in after if t > 1.0]
    rate = len(tail) / (max(tail) - min(tail))
    clean_rate = len(clean) / (CLEAN_S - 0.5)
    assert rate > 0.8 * clean_rate, f"{rate:.0f} samples/s after, {clean_rate:.0f} before"
    on_us, off_us = (t_on - t0) / 1e3, (t_off - t0) / 1e3
    ran = [m.log_time_us for m in read_messages(tmp_path / "jetson" / "recording.mcap")]
    gap_s = longest_gap_s(ran, on_us, off_us)
    print(f"  the jetson's longest gap while impaired {gap_s * 1e3:.0f} ms")
    assert gap_s < 1.0, "the Jetson's loop stalled while the link was impaired"
