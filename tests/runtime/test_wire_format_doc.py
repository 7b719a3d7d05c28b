"""docs/wire-format.md's example subscriber, run as it is against a live graph over zenoh.

The graph runs in a subprocess (``python -m ultrafine.tools.cli run --expose all``) with a
fixed loopback endpoint; the script extracted from the doc runs in another subprocess with only
zenoh, numpy and the standard library, and must decode every kind of message: a Scalar, a
Vector, a Blob and a message with a structured-array field (``wire_blocks.StarTable``).
"""

from __future__ import annotations

import ast
import json
import math
import os
import queue
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
DOC = HERE.parent.parent / "docs" / "wire-format.md"
FENCE = "```python wire-example"
ALLOWED_IMPORTS = {"zenoh", "numpy", "json", "struct", "sys"}
# The same record layout as wire_blocks.STAR_DTYPE, written out again as a cross-check.
STAR_DTYPE = np.dtype(
    [("x", "<f4"), ("y", "<f4"), ("flux", "<f8"), ("id", "<u4"), ("rgb", "u1", (3,))]
)
GRAPH = """\
name: wire-doc-test
clock: realtime
duration_s: {duration_s}
blocks:
  - {{name: sine, type: SineSource, params: {{rate_hz: 50.0, freq_hz: 1.0, offset: 10.0}}}}
  - {{name: src, type: "wire_blocks:WireSource", params: {{rate_hz: 20.0}}}}
processes:
  main: {{listen: ["{endpoint}"]}}
"""
NS = "ultrafine/wire-doc-test"


def extract_script(text: str) -> str:
    """The one fenced block that starts with ```python wire-example."""
    lines = text.splitlines()
    starts = [i for i, line in enumerate(lines) if line == FENCE]
    assert len(starts) == 1, f"expected one {FENCE!r} block, found {len(starts)}"
    body = lines[starts[0] + 1 :]
    end = next((i for i, line in enumerate(body) if line.startswith("```")), None)
    assert end is not None, "the wire-example block is not closed"
    return "\n".join(body[:end]) + "\n"


def free_endpoint() -> str:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def parse_line(line: str) -> dict:
    """``KEY TYPE vN FIELDS-JSON ARRAYS-JSON`` as the doc's script prints it."""
    key, type_name, version, rest = line.split(" ", 3)
    decoder = json.JSONDecoder()
    fields, end = decoder.raw_decode(rest)
    arrays, end2 = decoder.raw_decode(rest, end + 1)
    assert rest[end] == " " and end2 == len(rest.rstrip("\n")), line
    assert version.startswith("v"), line
    return {
        "key": key,
        "type": type_name,
        "version": int(version[1:]),
        "fields": fields,
        "arrays": arrays,
    }


def stop(proc: subprocess.Popen, timeout: float = 10) -> None:
    """End ``proc``: SIGTERM, then SIGKILL; never waits longer than ``timeout`` in all."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


def test_the_doc_has_one_standalone_example_script():
    script = extract_script(DOC.read_text(encoding="utf-8"))
    tree = ast.parse(script)
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            imported.add((node.module or "").split(".")[0])
    assert imported <= ALLOWED_IMPORTS, f"the example imports {sorted(imported - ALLOWED_IMPORTS)}"
    assert "pickle" not in script
    code_lines = [line for line in script.splitlines() if line.strip()]
    assert 10 <= len(code_lines) <= 30, f"{len(code_lines)} lines: no longer a short example"
    assert "ultrafine/**" in script and "sys.argv[1]" in script


def test_parse_line_reads_what_the_script_prints():
    line = 'k/a/b t/T v3 {"t_us": 1, "x": NaN, "s": "a } {"} {"v": ["float64", [2], [1.0, 2.0]]}'
    got = parse_line(line)
    assert got["key"] == "k/a/b" and got["type"] == "t/T" and got["version"] == 3
    assert math.isnan(got["fields"]["x"]) and got["fields"]["s"] == "a } {"
    assert got["arrays"] == {"v": ["float64", [2], [1.0, 2.0]]}


def _enough(seen: list[dict]) -> bool:
    by_type: dict[str, list[dict]] = {}
    for m in seen:
        by_type.setdefault(m["type"], []).append(m)
    tables = by_type.get("wiretest/StarTable", [])
    return (
        len(by_type.get("ultrafine/Scalar", [])) >= 10
        and len(by_type.get("ultrafine/Vector", [])) >= 4
        and len(by_type.get("ultrafine/Blob", [])) >= 4
        and len({m["fields"]["frame"] % 4 for m in tables}) == 4
    )


def test_the_doc_script_decodes_a_running_graph(tmp_path):
    script = tmp_path / "subscribe.py"
    script.write_text(extract_script(DOC.read_text(encoding="utf-8")), encoding="utf-8")
    endpoint = free_endpoint()
    graph = tmp_path / "wire-doc-test.yaml"
    graph.write_text(GRAPH.format(duration_s=20.0, endpoint=endpoint), encoding="utf-8")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(HERE)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    )
    env["PYTHONUNBUFFERED"] = "1"
    graph_err = tmp_path / "graph.stderr"
    sub_err = tmp_path / "subscriber.stderr"
    lines: queue.Queue[str | None] = queue.Queue()
    graph_proc = sub_proc = None
    try:
        with open(graph_err, "w") as err:
            graph_proc = subprocess.Popen(
                [sys.executable, "-m", "ultrafine.tools.cli", "run", str(graph)]
                + ["--expose", "all", "--quiet", "--out", str(tmp_path / "run")],
                cwd=tmp_path,
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=err,
            )
        deadline = time.monotonic() + 30
        while f"zenoh listening on {endpoint}" not in graph_err.read_text():
            assert graph_proc.poll() is None, f"the graph ended early:\n{graph_err.read_text()}"
            assert time.monotonic() < deadline, f"no endpoint line:\n{graph_err.read_text()}"
            time.sleep(0.05)

        with open(sub_err, "w") as err:
            sub_proc = subprocess.Popen(
                [sys.executable, str(script), endpoint],
                cwd=tmp_path,
                env=env,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=err,
                text=True,
            )

        def read(stream) -> None:
            for line in stream:
                lines.put(line)
            lines.put(None)

        threading.Thread(target=read, args=(sub_proc.stdout,), daemon=True).start()
        seen: list[dict] = []
        deadline = time.monotonic() + 30
        while not _enough(seen) and time.monotonic() < deadline:
            try:
                line = lines.get(timeout=0.5)
            except queue.Empty:
                continue
            if line is None:
                break
            seen.append(parse_line(line))
        assert _enough(seen), (
            f"after {len(seen)} messages, not every kind was seen; subscriber stderr:\n"
            f"{sub_err.read_text()}\ngraph stderr:\n{graph_err.read_text()}"
        )
        sub_proc.stdin.close()  # the script reads stdin to its end, then closes its session
        sub_proc.wait(timeout=15)
        assert sub_proc.returncode == 0, sub_err.read_text()
        stop(graph_proc)
        assert graph_proc.returncode == 0, graph_err.read_text()
    finally:
        for proc in (sub_proc, graph_proc):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait(timeout=5)
    assert "Traceback" not in sub_err.read_text(), sub_err.read_text()
    assert "dropped a bad message" not in graph_err.read_text()
    _check_messages(seen)


def _check_messages(seen: list[dict]) -> None:
    keys = {m["key"]: m["type"] for m in seen}
    assert keys == {
        f"{NS}/sine/out": "ultrafine/Scalar",
        f"{NS}/src/table": "wiretest/StarTable",
        f"{NS}/src/vec": "ultrafine/Vector",
        f"{NS}/src/blob": "ultrafine/Blob",
    }
    last_t: dict[str, int] = {}
    by_t: dict[int, dict[str, dict]] = {}
    for m in seen:
        fields, arrays, key = m["fields"], m["arrays"], m["key"]
        t_us = fields["t_us"]
        assert isinstance(t_us, int) and t_us >= 0
        assert t_us > last_t.get(key, -1), f"{key}: t_us not increasing"
        last_t[key] = t_us
        by_t.setdefault(t_us, {})[m["type"]] = m
        if m["type"] == "ultrafine/Scalar":
            assert m["version"] == 1 and set(fields) == {"t_us", "value"} and arrays == {}
            assert t_us % 20_000 == 0  # 50 Hz ticks
            expected = 10.0 + math.sin(2 * math.pi * t_us / 1e6)
            assert fields["value"] == pytest.approx(expected, abs=1e-9)
        elif m["type"] == "ultrafine/Vector":
            assert m["version"] == 1 and set(fields) == {"t_us"}
            dtype, shape, first = arrays["values"]
            assert (dtype, shape) == ("float64", [3])
            assert first == [t_us // 50_000, 0.5, -1.0]  # [k, 0.5, -1.0] at tick k of 20 Hz
        elif m["type"] == "ultrafine/Blob":
            assert m["version"] == 1 and set(fields) == {"t_us", "sent_ns"}
            assert arrays == {"data": ["uint8", [16], [0, 1, 2]]}
            assert fields["sent_ns"] == t_us // 50_000
        else:
            assert m["type"] == "wiretest/StarTable" and m["version"] == 3
            assert set(fields) == {"t_us", "frame", "label", "quality"}
            k = fields["frame"]
            assert t_us == k * 50_000 and fields["label"] == f"frame {k}"
            if k % 2:
                assert math.isnan(fields["quality"])  # NaN travels as a bare NaN token
            else:
                assert fields["quality"] == 0.75
            dtype, shape, first = arrays["stars"]
            assert dtype == str(STAR_DTYPE)
            assert shape == [k % 4 + 1]
            assert first == [
                [float(i), 2.0 * i, 1000.0, 100 + i, "[1 2 3]"] for i in range(min(3, k % 4 + 1))
            ]
    # the three outputs of src published at one tick carry the same tick number
    for group in by_t.values():
        if "wiretest/StarTable" in group and "ultrafine/Vector" in group:
            k = group["wiretest/StarTable"]["fields"]["frame"]
            assert group["ultrafine/Vector"]["arrays"]["values"][2][0] == k


def test_the_example_output_in_the_doc_parses():
    text = DOC.read_text(encoding="utf-8")
    shown = re.findall(r"^(ultrafine/\S+ \S+ v\d+ \{.*)$", text, flags=re.M)
    assert shown, "the doc shows no example output"
    for line in shown:
        parse_line(line)
