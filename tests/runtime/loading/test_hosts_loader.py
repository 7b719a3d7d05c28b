"""The hosts: section and host: on blocks: loading, line-numbered errors, diagrams, budget."""

from __future__ import annotations

import subprocess
import sys

import pytest

from ultrafine.runtime.hosts.budget import EVENT_BYTES, cross_host_budget
from ultrafine.runtime.loading.diagram import to_dot, to_mermaid
from ultrafine.runtime.loading.loader import load_graph
from ultrafine.runtime.loading.problems import GraphError

GOOD = """\
name: h
clock: realtime
vars: {ip: 10.0.0.2}
hosts:
  jetson: {listen: ["tcp/${ip}:7447"], connect: ["tcp/10.0.0.1:7447"], lease_ms: 2000}
  desktop: {listen: ["tcp/10.0.0.1:7447"]}
blocks:
  - {name: source, type: SineSource, host: jetson, params: {rate_hz: 50.0}}
  - {name: gain, type: Gain, host: jetson, process: fast}
  - {name: stats, type: SignalStats, host: desktop}
connections:
  - {from: source.out, to: gain.inp}
  - {from: gain.out, to: stats.inp}
"""


def _load(tmp_path, text: str):
    path = tmp_path / "g.yaml"
    path.write_text(text)
    return load_graph(path)


def _errors(tmp_path, text: str) -> list[str]:
    with pytest.raises(GraphError) as info:
        _load(tmp_path, text)
    return [f"{p.line}: {p.message}" for p in info.value.problems]


def test_hosts_load_with_vars_and_processes_default_to_the_host(tmp_path):
    g = _load(tmp_path, GOOD)
    assert g.hosts["jetson"].listen == ["tcp/10.0.0.2:7447"] and g.hosts["jetson"].lease_ms == 2000
    assert g.hosts["desktop"].mode == "peer" and g.hosts["desktop"].connect == []
    assert {b.name: (b.host, b.process) for b in g.blocks.values()} == {
        "source": ("jetson", "jetson"),
        "gain": ("jetson", "fast"),
        "stats": ("desktop", "desktop"),
    }
    assert set(g.processes_on("jetson")) == {"fast", "jetson"}
    assert [e.label for e in g.cross_host_edges()] == ["gain.out -> stats.inp"]
    assert g.resolved()["hosts"]["jetson"]["lease_ms"] == 2000


def test_bad_hosts_are_reported_with_their_lines(tmp_path):
    text = GOOD.replace("host: desktop}", "host: desktp}").replace(
        '  desktop: {listen: ["tcp/10.0.0.1:7447"]}',
        '  desktop: {listen: ["10.0.0.1"], mode: client}\n  spare: {}',
    )
    errors = _errors(tmp_path, text)
    assert any(
        e.startswith("6: host 'desktop': listen must be a list of endpoints") for e in errors
    )
    assert any(e.startswith("6: host 'desktop': mode client needs router") for e in errors)
    assert "7: host 'spare' has no blocks" in errors
    assert any(
        e.startswith("11: block 'stats': unknown host 'desktp' (did you mean 'desktop'?)")
        for e in errors
    ), errors


def test_every_block_needs_a_host_and_a_process_stays_on_one(tmp_path):
    text = GOOD.replace(", host: desktop}", "}").replace(
        "host: jetson, process: fast}", "host: desktop, process: jetson}"
    )
    errors = _errors(tmp_path, text)
    assert "10: block 'stats' needs host: one of jetson, desktop" in errors
    assert any(
        e.startswith("9: block 'gain': process 'jetson' is on host 'jetson'") for e in errors
    )


def test_host_without_hosts_section(tmp_path):
    text = "name: x\nduration_s: 1\nblocks:\n  - {name: s, type: SineSource, host: jetson}\n"
    assert _errors(tmp_path, text) == [
        "4: block 's' names host 'jetson' but the graph has no hosts:"
    ]


def test_diagrams_cluster_hosts_and_label_crossing_edges(tmp_path):
    g = _load(tmp_path, GOOD)
    mermaid, dot = to_mermaid(g), to_dot(g)
    assert 'subgraph host_jetson["host jetson"]' in mermaid
    assert "gain ==>|" in mermaid and "crosses hosts" in mermaid
    assert "source -->|" in mermaid  # within a host: a plain arrow
    assert 'subgraph "cluster_host_desktop"' in dot and "penwidth=3" in dot
    rate, size, bytes_s = cross_host_budget(g)["gain.out -> stats.inp"]
    assert rate == 50.0 and 50 < size < 500 and bytes_s == rate * size


def test_event_packets_are_budgeted_from_the_event_rate(repo):
    g = load_graph(repo / "graphs/desktop-jetson-hil.yaml", {"loop_hz": 20.0})
    rate, size, bytes_s = cross_host_budget(g)["camera.events -> batcher.packets"]
    assert rate == 20.0
    assert size == pytest.approx(1e5 / 20.0 * EVENT_BYTES, rel=0.01)
    assert bytes_s == pytest.approx(1.3e6, rel=0.01)


@pytest.mark.parametrize("name", ["desktop-jetson", "desktop-jetson-hil"])
def test_the_deployment_graphs_check(repo, name):
    r = subprocess.run(
        [sys.executable, "-m", "ultrafine.tools.cli", "check", str(repo / f"graphs/{name}.yaml")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    g = load_graph(repo / f"graphs/{name}.yaml")
    assert set(g.hosts) == {"jetson", "desktop"}
    jetson = {b.name for b in g.blocks.values() if b.host == "jetson"}
    assert {"tracker", "kalman", "pid", "stage"} <= jetson
    assert g.blocks["stage"].params["channel"] == "can0"
    for edge in g.edges:  # the control path's edges are fresh-or-nothing
        if edge.dst in ("pid", "stage") and not edge.hold:
            assert edge.policy == "latest" and edge.max_age_ms is not None, edge.label


def test_zenoh_config_is_a_file_relative_to_the_graph(tmp_path):
    (tmp_path / "zenoh").mkdir()
    (tmp_path / "zenoh" / "jetson.json5").write_text("{}\n")
    text = GOOD.replace("lease_ms: 2000}", "lease_ms: 2000, zenoh_config: zenoh/jetson.json5}")
    g = _load(tmp_path, text)
    assert g.hosts["jetson"].zenoh_config == str(tmp_path.resolve() / "zenoh" / "jetson.json5")
    assert g.hosts["desktop"].zenoh_config is None
    assert g.resolved()["hosts"]["jetson"]["zenoh_config"].endswith("zenoh/jetson.json5")
    missing = text.replace('  desktop: {listen: ["tcp/10.0.0.1:7447"]}',
                           '  desktop:\n    listen: ["tcp/10.0.0.1:7447"]\n'
                           "    zenoh_config: zenoh/desktop.json5")  # fmt: skip
    errors = _errors(tmp_path, missing)
    assert len(errors) == 1 and errors[0].startswith("8: host 'desktop': zenoh_config"), errors
    assert "no such file" in errors[0] and str(tmp_path / "zenoh" / "desktop.json5") in errors[0]
    assert _errors(tmp_path, text.replace("zenoh/jetson.json5", "[1]")) == [
        "5: host 'jetson': zenoh_config must be a path to a zenoh json5 file"
    ]
