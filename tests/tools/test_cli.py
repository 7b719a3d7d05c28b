"""The ultrafine command line, run as a user runs it."""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys

CLI = [sys.executable, "-m", "ultrafine.tools.cli"]


def ultrafine(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(CLI + list(args), capture_output=True, text=True, timeout=60)


def test_version():
    result = ultrafine("--version")
    assert result.returncode == 0 and result.stdout.startswith("ultrafine ")


def test_check_ok_and_errors_exit_2_with_file_and_line(tmp_path, repo):
    ok = ultrafine("check", str(repo / "graphs/demo-feedback.yaml"))
    assert ok.returncode == 0 and ": ok (" in ok.stdout
    bad = tmp_path / "bad.yaml"
    bad.write_text("blocks:\n  - {name: a, type: Gainn}\n  - {name: a, type: Gain}\n")
    result = ultrafine("check", str(bad))
    assert result.returncode == 2
    lines = result.stderr.splitlines()
    assert f"{bad}:2: block 'a': unknown block type 'Gainn' (did you mean 'Gain'?)" in lines
    assert f"{bad}:3: duplicate block name 'a' (first defined at line 2)" in lines
    assert lines[-1] == f"ultrafine: 2 errors in {bad}"
    assert "Traceback" not in result.stderr


def test_set_needs_name_equals_value(repo):
    result = ultrafine("check", str(repo / "graphs/demo-feedback.yaml"), "--set", "kp")
    assert result.returncode == 2 and "--set expects NAME=VALUE" in result.stderr


def test_set_overrides_reach_the_run(tmp_path, repo):
    out = tmp_path / "run"
    result = ultrafine(
        "run",
        str(repo / "graphs/demo-feedback.yaml"),
        "--set",
        "kp=9",
        "--set",
        "plant.tau_s=0.05",
        "--duration",
        "3",
        "--seed",
        "4",
        "--out",
        str(out),
    )
    assert result.returncode == 0, result.stderr
    assert "tracking_error_mean" in result.stdout and "median ms" in result.stdout
    run = json.loads((out / "run.json").read_text())
    params = {b["name"]: b["params"] for b in run["graph"]["blocks"]}
    assert params["controller"]["k"] == 9.0 and params["plant"]["tau_s"] == 0.05
    assert run["graph_time_s"] == 3.0 and run["seed"] == 4
    metrics = json.loads((out / "metrics.json").read_text())
    assert abs(metrics["tracking_error_mean"] - 0.1) < 1e-6


def test_blocks_json_describes_ports_and_params():
    result = ultrafine("blocks", "--json")
    assert result.returncode == 0
    blocks = json.loads(result.stdout)
    gain = blocks["Gain"]
    assert gain["inputs"]["inp"]["type"] == "ultrafine/Scalar"
    assert gain["outputs"]["out"]["type"] == "ultrafine/Scalar"
    assert gain["params"]["k"] == {
        "type": "float",
        "doc": "gain",
        "unit": "",
        "required": False,
        "default": 1.0,
    }
    assert blocks["SineSource"]["params"]["rate_hz"]["unit"] == "Hz"
    assert blocks["SineSource"]["params"]["rate_hz"]["gt"] == 0
    text = ultrafine("blocks").stdout
    assert "Gain: Multiply a signal by a constant" in text


def test_graph_diagrams_show_processes_as_clusters(repo):
    path = str(repo / "graphs/demo-two-process.yaml")
    mermaid = ultrafine("graph", path, "--format", "mermaid").stdout
    assert mermaid.startswith("flowchart LR")
    assert 'subgraph ground["process ground"]' in mermaid and "source -->" in mermaid
    dot = ultrafine("graph", path, "--format", "dot").stdout
    assert 'subgraph "cluster_payload"' in dot and '"source" -> "gain"' in dot
    loop = ultrafine("graph", str(repo / "graphs/demo-feedback.yaml")).stdout
    assert "controller -.->" in loop  # the hold edge that breaks the cycle is dashed


def test_default_out_dir_is_under_runs(tmp_path, repo):
    result = subprocess.run(
        CLI + ["run", str(repo / "graphs/demo-feedback.yaml"), "--quiet"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
    )
    assert result.returncode == 0
    (folder,) = (tmp_path / "runs").iterdir()
    assert folder.name.startswith("demo-feedback-") and folder.name.endswith("Z")
    assert (folder / "run.json").exists() and (folder / "metrics.json").exists()


def test_progress_line_on_a_terminal_and_not_when_quiet(repo, tmp_path):
    import os
    import pty

    def terminal_output(*extra: str) -> str:
        master, slave = pty.openpty()
        proc = subprocess.Popen(
            CLI
            + [
                "run",
                str(repo / "graphs/demo-feedback.yaml"),
                "--set",
                "duration_s=60",
                "--out",
                str(tmp_path / "r"),
                *extra,
            ],
            stdin=slave,
            stdout=slave,
            stderr=slave,
        )
        os.close(slave)
        chunks = []
        while True:
            try:
                data = os.read(master, 4096)
            except OSError:
                break
            if not data:
                break
            chunks.append(data)
        proc.wait(timeout=60)
        os.close(master)
        return b"".join(chunks).decode(errors="replace")

    shown = terminal_output()
    assert "graph time" in shown and "realtime" in shown and "msg/s" in shown
    assert "median ms" in shown  # the summary table
    quiet = terminal_output("--quiet")
    assert "graph time" not in quiet and "median ms" not in quiet


def test_set_values_are_yaml_scalars_or_flow_collections():
    from ultrafine.runtime.loading.yamlsrc import parse_scalar

    assert parse_scalar("1e-8") == 1e-8 and parse_scalar("true") is True
    assert parse_scalar("[47, 83.5]") == [47, 83.5]
    assert parse_scalar("{kind: sine, freq_hz: 80}") == {"kind": "sine", "freq_hz": 80}
    assert parse_scalar("- a") == "- a"  # block syntax stays text (a path, say)
    assert parse_scalar("runs/a.raw") == "runs/a.raw"


def test_help_description_names_every_command():
    from ultrafine.tools.cli import build_parser

    (commands,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    assert {"run", "check", "blocks", "graph", "bench", "reproduce", "view", "inspect"} <= set(
        commands.choices
    )
    result = ultrafine("--help")
    assert result.returncode == 0
    description = " ".join(result.stdout.split("\n\n")[1].split())  # the paragraph after usage
    for name in commands.choices:
        assert re.search(rf"\b{re.escape(name)}\b", description), (name, description)


def test_inspect_knows_mcap_recordings(tmp_path):
    assert ".mcap" in ultrafine("inspect", "--help").stdout
    unknown = tmp_path / "capture.xyz"
    unknown.write_bytes(b"not events")
    result = ultrafine("inspect", str(unknown))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    (line,) = result.stderr.splitlines()
    assert f"{unknown}: unknown file format '.xyz' (known: " in line
    assert ".raw" in line and ".aedat4" in line and line.endswith(", .mcap)")


def test_results_folder_is_the_last_line_of_stdout_after_the_table(tmp_path, repo):
    out = tmp_path / "run"
    graph = str(repo / "graphs/demo-one-process.yaml")
    result = ultrafine("run", graph, "--out", str(out))
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[-1] == f"results in {out}"
    assert any("median ms" in line for line in lines[:-1])  # the table came first
    assert "results in" not in result.stderr
    quiet = ultrafine("run", graph, "--out", str(out), "--quiet")
    assert quiet.returncode == 0 and quiet.stdout == f"results in {out}\n"


def test_a_failed_start_is_one_line_naming_the_block_and_the_file(tmp_path, repo):
    """The replay pipeline with a block whose start opens a file that is gone: one error
    line, exit 1, and none from the stop() of the blocks that never started."""
    import numpy as np

    from ultrafine.blocks.messages.events import EVENT_DTYPE
    from ultrafine.drivers.eventfiles.writers import write_events

    ev = np.zeros(100, EVENT_DTYPE)
    ev["t"] = np.arange(100) * 1000
    write_events(tmp_path / "e.raw", ev, 1280, 720)
    gone = tmp_path / "gone" / "log.raw"
    graph = (
        (repo / "graphs/replay-open-loop.yaml")
        .read_text()
        .replace(
            "blocks:\n",
            f"blocks:\n  - {{name: camera_log, type: 'tests_blocks:OpensAtStart', "
            f"params: {{path: '{gone}'}}}}\n",
            1,
        )
    )
    (tmp_path / "g.yaml").write_text(graph)
    out = tmp_path / "run"
    r = ultrafine("run", str(tmp_path / "g.yaml"), "--set", f"events={tmp_path / 'e.raw'}",
                  "--out", str(out))  # fmt: skip
    assert r.returncode == 1
    assert r.stderr.splitlines() == [
        f"ultrafine: block 'camera_log' failed in start: FileNotFoundError: [Errno 2] "
        f"No such file or directory: '{gone}'"
    ], r.stderr
    assert r.stdout == f"results in {out}\n"  # no table of blocks that never ran
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "failed" and len(run["problems"]) == 1
