"""The veth link between the two hosts drops and returns while both sides run.

A short outage (under the zenoh lease) keeps the session: TCP delivers what was queued,
late, and the freshness-checked edge drops it as stale (counted, never acted on). A long
outage (over the lease) ends the session; zenoh re-dials and samples flow again without
restarting either side. ``tc netem`` delay and loss are applied where the kernel has
netem; the measured figures are printed (pytest -s).
"""

from __future__ import annotations

import json
import signal
import time

import pytest
from netns import TWO_HOSTS_GRAPH, TwoHosts, graph_t0_ns, longest_gap_s, stop, wait_recorded

import ultrafine.blocks.messages  # noqa: F401 - registers the message types for decode
from ultrafine.runtime.recording.read import read_messages

pytestmark = pytest.mark.slow
FRESH = TWO_HOSTS_GRAPH.replace(
    "- {from: gain.out, to: stats.inp}",
    "- {from: gain.out, to: stats.inp, policy: latest, max_age_ms: 50}",
)
LONG_S = 300.0  # graph time asked for: each run is stopped once it has shown what is tested
RATE_HZ = 200.0  # the jetson's source
TOPIC = {"gain.out"}


@pytest.fixture
def hosts():
    h = TwoHosts()
    if not h.real:
        pytest.skip(f"no network namespaces here ({h.why_not}): the link cannot be cut")
    yield h
    h.close()


def _run_with_outage(hosts, tmp_path, lease_ms: int, outage_s: float, netem=None) -> dict:
    """Both hosts run the graph (each recording gain.out); once the desktop has recorded a
    second of samples the link goes down for ``outage_s`` and comes back; once the desktop
    has recorded 3 s of graph time after that, both are stopped with SIGINT."""
    graph = tmp_path / "fresh.yaml"
    graph.write_text(FRESH)
    sets = hosts.sets() + ["--set", f"duration_s={LONG_S}", "--set", f"lease_ms={lease_ms}"]
    procs = {}
    for host in ("jetson", "desktop"):
        args = ["run", str(graph), "--host", host, "--out", str(tmp_path / host), "--quiet",
                "--record", "gain.out"]  # fmt: skip
        procs[host] = hosts.start(host, args + sets, tmp_path / f"{host}.log")
    rec = tmp_path / "desktop" / "recording.mcap"
    try:
        t0 = graph_t0_ns(tmp_path / "desktop.log", procs["desktop"], 120)
        if netem:
            why = hosts.netem(netem)
            if why:
                pytest.skip(f"tc netem is not available here: {why}")
        wait_recorded(rec, TOPIC, lambda m: len(m) >= RATE_HZ, procs["desktop"], 120,
                      "a second of samples recorded")  # fmt: skip
        down = time.time_ns()
        hosts.link(False)
        time.sleep(outage_s)  # the fault itself: a set time without the link
        hosts.link(True)
        up = time.time_ns()
        up_us = (up - t0) / 1e3
        wait_recorded(rec, TOPIC, lambda m: bool(m) and m[-1].log_time_us > up_us + 3e6,
                      procs["desktop"], 120, "samples 3 s after the link returned")  # fmt: skip
        for host, proc in procs.items():
            assert stop(proc, signal.SIGINT, 30) == 0, (tmp_path / f"{host}.log").read_text()
    finally:
        for proc in procs.values():
            stop(proc)
    runs = {h: json.loads((tmp_path / h / "run.json").read_text()) for h in procs}
    assert all(r["status"] == "stopped" for r in runs.values())
    assert abs(runs["desktop"]["t0_wall_ns"] - t0) < 10_000  # the log line has us
    ran = [m.log_time_us for m in read_messages(tmp_path / "jetson" / "recording.mcap", TOPIC)]
    recorded = [m.log_time_us for m in read_messages(rec, TOPIC)]
    down_us = (down - t0) / 1e3
    return {"runs": runs, "down_us": down_us, "up_us": up_us, "t": recorded, "ran": ran,
            "jetson_gap_s": longest_gap_s(ran, down_us, up_us + 1e6)}  # fmt: skip


def _ticks(r: dict, from_us: float, to_us: float) -> int:
    """The jetson's own samples between two graph times (its loop ran then)."""
    return sum(from_us < t < to_us for t in r["ran"])


def test_a_short_outage_delivers_late_and_the_stale_samples_are_dropped(hosts, tmp_path):
    r = _run_with_outage(hosts, tmp_path, lease_ms=5000, outage_s=1.0)
    desktop, jetson = r["runs"]["desktop"], r["runs"]["jetson"]
    edge = desktop["edges"]["gain.out -> stats.inp"]
    link = desktop["links"]["gain.out @ desktop"]
    print(f"\nshort outage: stale {edge['stale']}, superseded {edge['superseded']}, delivered "
          f"{edge['delivered']}, lost {link['lost']}, worst latency {link['max_ms']:.0f} ms, "
          f"jetson ticks skipped {jetson['blocks']['source']['cycle_slips']}, its longest gap "
          f"during the outage {r['jetson_gap_s'] * 1e3:.0f} ms")  # fmt: skip
    # the loop runs on while the link is down (not a gap of a set length: a busy machine
    # starves any process for a second now and then; a stopped loop never ticks again)
    assert _ticks(r, r["down_us"], r["up_us"] + 1e6) > 0, "the jetson's loop stopped"
    # ~1 s at 200 Hz came at once, late: superseded by the newest or stale, both counted
    assert edge["stale"] + edge["superseded"] >= 100
    assert link["max_ms"] >= 500
    metrics = json.loads((tmp_path / "desktop" / "metrics.json").read_text())
    assert metrics["out_count"] == edge["delivered"]  # stale samples never reached stats
    after = [t for t in r["t"] if t > r["up_us"] + 3_000_000]
    assert after, "nothing came after the link returned"


def test_a_long_outage_ends_the_session_and_zenoh_redials(hosts, tmp_path):
    r = _run_with_outage(hosts, tmp_path, lease_ms=1000, outage_s=2.5)
    desktop, jetson = r["runs"]["desktop"], r["runs"]["jetson"]
    link = desktop["links"]["gain.out @ desktop"]
    events = [(e["what"], e["alive"]) for e in desktop["link_events"]]
    assert ("host jetson", False) in events and events.count(("host jetson", True)) >= 2
    # the session's end stalls the jetson's gateway briefly (measured at idle: up to ~0.2 s
    # of 5 ms ticks skipped, docs/deployment.md; 2.25 s beside two busy loops): the loop
    # runs on, it does not stop
    source = jetson["blocks"]["source"]
    print(f"\njetson source: {source['calls']} ticks, {source['cycle_slips']} skipped, its "
          f"longest gap during the outage {r['jetson_gap_s'] * 1e3:.0f} ms")  # fmt: skip
    # after the session's end (the 1 s lease), before the link is back and settled: a
    # loop blocked on the dead session would not tick there
    after_end_us = r["down_us"] + 1e6
    assert _ticks(r, after_end_us, r["up_us"] + 1e6) > 0, "the jetson's loop stopped"
    # published while no session carried them, not buffered and replayed: 630 at idle (the
    # whole outage), 175-191 with the suite and busy loops beside it, where the jetson's
    # gateway numbered fewer of them (its loop skipped no ticks): more than half of one
    # lease's samples (1 s at 200 Hz) however loaded
    assert link["lost"] >= 100
    resumed = [t for t in r["t"] if t > r["up_us"]]
    assert resumed, "samples never flowed again"
    recovery_ms = (resumed[0] - r["up_us"]) / 1e3
    print(f"\nlong outage: lost {link['lost']}, first sample {recovery_ms:.0f} ms after the "
          f"link returned")  # fmt: skip
    assert recovery_ms < 3000


def test_netem_delay_and_loss(hosts, tmp_path):
    """20 ms each way and 2 % loss: TCP hides the loss; the latency shows the delay."""
    r = _run_with_outage(hosts, tmp_path, 3000, 0.0, netem=["delay", "20ms", "loss", "2%"])
    link = r["runs"]["desktop"]["links"]["gain.out @ desktop"]
    print(f"\nnetem: p50 {link['p50_ms']:.1f} ms, p99 {link['p99_ms']:.1f} ms")
    assert 20 <= link["p50_ms"] < 200 and link["lost"] == 0
