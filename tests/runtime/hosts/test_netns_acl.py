"""Access control across the link, from the CLI: only the Jetson's controller drives the stage.

The desktop-jetson graph runs split over mutual TLS (``zenoh_config:`` on both hosts,
the graphs/zenoh/ templates, certificates made with openssl), with the stage in its own
process on the Jetson, so the command edge ``pid.command -> stage.command`` goes over
zenoh through the Jetson's gateway. While it runs, two foreign sessions in the desktop's
namespace publish stage commands far off the loop's targets: one with the desktop's
certificate dialling the Jetson's gateway, one with another certificate of the mission
CA dialling the desktop's gateway (which forwards to the Jetson). Both are connected and
see the stage's subscription, yet the stage sees none of their commands; the PID's
commands arrive and the loop runs.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys

import pytest
from certs import have_openssl, make_certs, template
from netns import TwoHosts, stop, wait_for, wait_recorded

import ultrafine.blocks.messages.stage  # noqa: F401 - registers the stage messages for decode
from ultrafine.runtime.recording.read import read_messages
from ultrafine.runtime.wire import decode

pytestmark = pytest.mark.slow
LONG_S, FOREIGN_UM = 300.0, 490.0  # graph time asked for (the run is stopped); travel +-500 um

#: Publishes far-off stage commands (t_us in the future: never stale) from two sessions.
INTRUDER = """
import json, sys, time
from ultrafine.blocks.messages.stage import StageCommand
from ultrafine.runtime.transport import ZenohTransport
from ultrafine.runtime.wire import encode
key, x, sessions = sys.argv[1], float(sys.argv[2]), json.loads(sys.argv[3])
out, puts, kept = {}, [], []
for name, (endpoint, cfg) in sessions.items():
    t = ZenohTransport([], [endpoint], config_file=cfg)
    kept.append(t)  # the session lives as long as its publisher is used
    puts.append(t.publisher(key, lossless=False))
    out[name] = {"matched": not t.wait_matched(10.0)}
for seq in range(250):
    for put in puts:
        put(encode(StageCommand(t_us=10**12, x_um=x, y_um=x, seq=10**6 + seq)))
    time.sleep(0.01)
time.sleep(0.5)
print(json.dumps(out), flush=True)
"""


@pytest.fixture
def hosts():
    h = TwoHosts()
    if not h.real:
        pytest.skip(f"no network namespaces here ({h.why_not}): the hosts need them")
    yield h
    h.close()


def _tls_graph(repo, tmp_path) -> str:
    """desktop-jetson.yaml over TLS with both templates, the stage in its own process."""
    certs = make_certs(tmp_path)
    (tmp_path / "zenoh").mkdir()
    for name in ("jetson.json5", "desktop.json5"):
        template(certs, name, out=tmp_path / "zenoh" / name)
    text = (repo / "graphs" / "desktop-jetson.yaml").read_text().replace('"tcp/', '"tls/')
    for host in ("jetson", "desktop"):
        text = text.replace(
            f"  {host}:\n    mode: peer\n",
            f"  {host}:\n    mode: peer\n    zenoh_config: zenoh/{host}.json5\n",
        )
    (tmp_path / "tls.yaml").write_text(text)
    shutil.copytree(repo / "graphs" / "parts", tmp_path / "parts")  # the Jetson's parts
    part = tmp_path / "parts" / "stage-control.yaml"  # the stage in a process of its own
    stage = "{name: stage, type: CanStage, "
    assert stage in part.read_text()
    part.write_text(part.read_text().replace(stage, stage + "process: stage, "))
    return str(tmp_path / "tls.yaml")


def test_foreign_sessions_cannot_drive_the_stage_over_tls(hosts, repo, tmp_path):
    if not have_openssl():
        pytest.skip("openssl is not installed: certificates cannot be made")
    graph = _tls_graph(repo, tmp_path)
    procs = {}
    for host in ("jetson", "desktop"):
        args = ["run", graph, "--host", host, "--out", str(tmp_path / host), "--quiet",
                "--set", f"duration_s={LONG_S}", "--set", "can_interface=virtual",
                "--set", "simulate_drive=true", "--set", f"can_channel=uf-acl-{tmp_path.name}",
                *hosts.sets()]  # fmt: skip
        if host == "jetson":
            args += ["--record", "stage.state", "--record", "pid.command"]
        procs[host] = hosts.start(host, args, tmp_path / f"{host}.log")
    rec = tmp_path / "jetson" / "recording.mcap"
    try:
        wait_for(tmp_path / "jetson.log", "processes running", procs["jetson"], 120)
        wait_recorded(rec, {"pid.command"}, lambda m: len(m) >= 5, procs["jetson"], 120,
                      "the loop commanding the stage")  # fmt: skip
        gateways = {"jetson": f"tls/{hosts.ip['jetson']}:7447",
                    "desktop": f"tls/{hosts.ip['desktop']}:7447"}  # fmt: skip
        client = {cn: str(template(tmp_path, "client.json5", cn)) for cn in ("desktop", "intruder")}
        sessions = {"desktop's certificate -> jetson": (gateways["jetson"], client["desktop"]),
                    "intruder -> desktop": (gateways["desktop"], client["intruder"])}  # fmt: skip
        intruder = subprocess.run(
            hosts.prefix("desktop") + [sys.executable, "-c", INTRUDER,
             "ultrafine/desktop-jetson/pid/command", str(FOREIGN_UM), json.dumps(sessions)],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        assert intruder.returncode == 0, intruder.stderr
        n = len(list(read_messages(rec, {"pid.command"})))
        wait_recorded(rec, {"pid.command"}, lambda m: len(m) >= max(n + 10, 20), procs["jetson"],
                      120, "the loop commanding the stage after the intruders")  # fmt: skip
        for host, proc in procs.items():
            assert stop(proc, signal.SIGINT, 30) == 0, (tmp_path / f"{host}.log").read_text()
    finally:
        for proc in procs.values():
            stop(proc)
    seen = json.loads(intruder.stdout.strip().splitlines()[-1])
    assert all(s["matched"] for s in seen.values()), f"foreign sessions not connected: {seen}"
    run = json.loads((tmp_path / "jetson" / "run.json").read_text())
    assert run["blocks"]["stage"]["process"] == "stage"  # the command edge crossed zenoh
    rec = tmp_path / "jetson" / "recording.mcap"
    recorded = [decode(m.data) for m in read_messages(rec, {"pid.command"})]
    cmds = [c for c in recorded if c.seq < 10**6]  # the PID's (the foreign ones count from 1e6)
    states = [decode(m.data) for m in read_messages(rec, {"stage.state"})]
    edge = run["edges"]["pid.command -> stage.command"]
    taken = edge["delivered"] + edge["stale"] + edge["superseded"]
    received = run["links"].get("pid.command @ stage", {}).get("received", 0)  # on the key
    reach = max(abs(s.x_um) for s in states)
    asked = max(abs(c.x_um) for c in cmds)  # the PID's farthest target
    # the foreign commands ask for FOREIGN_UM on both axes; the circle's own path, 207 um in
    # radius from the origin, has both that far out at most 207 um (its x alone reaches
    # 415 um after half a lap, 22 s: a slow machine's run gets there)
    both = max(min(abs(s.x_um), abs(s.y_um)) for s in states)
    print(f"\nTLS + ACL: {len(cmds)} PID commands, stage edge {edge}, stage reach {reach:.1f} um "
          f"(PID's farthest {asked:.1f} um), "
          f"foreign sessions {seen}")  # fmt: skip
    assert len(cmds) >= 20, "the PID's commands did not flow"
    assert len(recorded) == len(cmds), "foreign commands reached the Jetson's processes"
    # every PID command reached the stage's input (delivered, or superseded by a newer one
    # or stale on a loaded machine: both counted); the last few may be in flight at the stop
    assert taken >= 0.9 * len(cmds), "the PID's commands did not reach the stage"
    assert edge["delivered"] > 0
    assert taken <= len(cmds), f"the stage's input took {taken} commands, the PID sent {len(cmds)}"
    assert received <= len(cmds), f"the stage's process got {received}, the PID sent {len(cmds)}"
    assert reach < asked + 25.0, f"the stage went to {reach:.1f} um"
    assert both < FOREIGN_UM / 2, f"the stage went to {both:.1f} um on both axes"
