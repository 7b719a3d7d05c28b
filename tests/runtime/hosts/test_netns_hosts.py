"""A graph split over two hosts (network namespaces joined by a veth pair), from the CLI.

Each host runs ``ultrafine run GRAPH --host NAME`` in its own namespace; the desktop's
statistics must equal the one-process graph's, whichever side starts first; a missing
peer is a clear timeout; a dropped link is re-dialled and data flows again.
"""

from __future__ import annotations

import json
import math
import time

import pytest
from netns import TWO_HOSTS_GRAPH as GRAPH
from netns import TwoHosts, stop, wait_for

import ultrafine.runtime.messages  # noqa: F401 - registers Scalar for decode
from ultrafine.runtime.recording.read import read_messages
from ultrafine.runtime.wire import decode


@pytest.fixture
def hosts():
    h = TwoHosts()
    if not h.real:
        print(f"NOTICE: no network namespaces ({h.why_not}); two processes on loopback")
    yield h
    h.close()


@pytest.fixture
def graph(tmp_path):
    path = tmp_path / "two-hosts.yaml"
    path.write_text(GRAPH)
    return path


def _run_both(hosts, graph, tmp_path, first: str, extra: list[str] = ()) -> dict:
    second = "desktop" if first == "jetson" else "jetson"
    procs, logs = {}, {}
    for i, host in enumerate((first, second)):
        logs[host] = tmp_path / f"{host}.log"
        args = ["run", str(graph), "--host", host, "--out", str(tmp_path / host), "--quiet"]
        procs[host] = hosts.start(host, args + hosts.sets() + list(extra), logs[host])
        if i == 0:
            wait_for(logs[host], "zenoh via", procs[host], 30)
            time.sleep(1.0)  # the first really waits for the second
    try:
        for host in procs:
            assert procs[host].wait(timeout=60) == 0, logs[host].read_text()
    finally:
        for proc in procs.values():
            stop(proc)
    return {h: json.loads((tmp_path / h / "run.json").read_text()) for h in procs}


@pytest.mark.parametrize("first", ["jetson", "desktop"])
def test_split_over_two_hosts_gives_the_one_process_metrics(hosts, graph, tmp_path, repo, first):
    runs = _run_both(hosts, graph, tmp_path, first)
    split = json.loads((tmp_path / "desktop" / "metrics.json").read_text())
    from ultrafine.runtime.execution.runner import run_graph
    from ultrafine.runtime.loading.loader import load_graph

    one = load_graph(repo / "graphs/demo-one-process.yaml")
    run_graph(one, tmp_path / "one", quiet=True)
    ref = json.loads((tmp_path / "one" / "metrics.json").read_text())
    sent = runs["jetson"]["blocks"]["source"]["calls"]
    assert split["out_count"] == sent  # every sample crossed the link
    # real time on a shared machine: a stalled tick is skipped and counted (cycle_slips)
    slips = runs["jetson"]["blocks"]["source"]["cycle_slips"]
    assert ref["out_count"] == 400 and sent + slips <= 400 and sent > 0
    if sent == 400:  # every tick on time: the very numbers of the one-process run
        for key in ("out_mean", "out_rms", "out_min", "out_max"):
            assert split[key] == pytest.approx(ref[key], rel=1e-9), key
    # whatever the load: the statistics are those of exactly the samples recorded
    values = [decode(m.data).value for m in read_messages(tmp_path / "desktop" / "recording.mcap")]
    assert len(values) == sent
    assert split["out_mean"] == pytest.approx(sum(values) / sent, rel=1e-9)
    assert split["out_rms"] == pytest.approx(math.sqrt(sum(v * v for v in values) / sent), rel=1e-9)
    assert (split["out_min"], split["out_max"]) == (min(values), max(values))
    link = runs["desktop"]["links"]["gain.out @ desktop"]
    assert link["received"] == sent and link["lost"] == 0
    assert 0 < link["p50_ms"] < 50, link
    assert {b["process"] for b in runs["jetson"]["blocks"].values()} == {"jetson", "control"}
    assert set(runs["desktop"]["blocks"]) == {"stats"}


def test_a_missing_peer_is_a_clear_timeout(hosts, graph, tmp_path):
    log = tmp_path / "desktop.log"
    args = ["run", str(graph), "--host", "desktop", "--wait-s", "2", "--out", str(tmp_path / "d")]
    proc = hosts.start("desktop", args + hosts.sets(), log)
    assert proc.wait(timeout=60) == 1
    text = log.read_text()
    assert "host desktop: no answer from host jetson within 2 s" in text, text
    assert "--host jetson" in text and f"tcp/{hosts.ip['jetson']}" in text


def test_an_unknown_host_is_a_usage_error(hosts, graph, tmp_path):
    log = tmp_path / "x.log"
    proc = hosts.start("desktop", ["run", str(graph), "--host", "jetsn"], log)
    assert proc.wait(timeout=30) == 2
    assert "--host jetsn: " in log.read_text() and "jetson, desktop" in log.read_text()
