"""Crash safety: SIGKILL a real ``ultrafine run`` that records, then read what it left.

Each message is a Blob stamped with the host's monotonic clock when it was published
(``tools/bench_runtime.py:StampSource``), so the time lost is measured, not assumed: the
newest recorded stamp against the moment of the kill.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from ultrafine.runtime.messages import Blob
from ultrafine.runtime.recording.read import RecordingError, read_messages, scan
from ultrafine.runtime.wire import decode

CLI = [sys.executable, "-m", "ultrafine.tools.cli"]
FLUSH_S = 0.5

GRAPH = """
name: crash-{clock}
clock: {clock}
duration_s: 100000
blocks:
  - {{name: src, type: "ultrafine.tools.bench_runtime:StampSource",
     params: {{rate_hz: {rate_hz}, payload_bytes: 256}}}}
  - {{name: sink, type: "ultrafine.tools.bench_runtime:StampSink"}}
connections:
  - {{from: src.out, to: sink.inp}}
record: {{ports: [src.out], flush_s: {flush_s}}}
"""


def _wait_for_data(path, proc, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.stderr.read()
        try:
            if scan(path).end > 4096:  # header plus at least one chunk
                return
        except RecordingError:  # not there yet, or still empty (nothing flushed yet)
            pass
        time.sleep(0.05)
    raise AssertionError("the recording never grew")


# realtime: paced at 200 Hz; virtual: as fast as the CPU goes (much more data per second)
@pytest.mark.parametrize("clock,rate_hz", [("realtime", 200.0), ("virtual", 1000.0)])
def test_sigkill_loses_at_most_flush_s(tmp_path, clock, rate_hz):
    graph = tmp_path / "crash.yaml"
    graph.write_text(GRAPH.format(clock=clock, rate_hz=rate_hz, flush_s=FLUSH_S))
    out = tmp_path / "run"
    proc = subprocess.Popen(
        CLI + ["run", str(graph), "--out", str(out), "--quiet"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    recording = out / "recording.mcap"
    try:
        _wait_for_data(recording, proc)
        time.sleep(2.0)  # several flushes into the run
        killed_ns = time.monotonic_ns()
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL

    found = scan(recording)
    assert not found.complete  # no summary, no footer: the recorder never closed
    messages = [decode(m.data) for m in read_messages(recording)]
    assert len(messages) > 2.0 * rate_hz  # at least the first couple of seconds
    assert all(isinstance(m, Blob) and m.data.nbytes == 256 for m in messages)
    t_us = [m.t_us for m in messages]
    assert t_us == sorted(t_us) and len(set(t_us)) == len(t_us)
    lost_s = (killed_ns - messages[-1].sent_ns) / 1e9
    print(f"{clock}: {len(messages)} messages recovered, newest {lost_s:.3f} s before the kill")
    # at most flush_s, plus one tick of the source, plus scheduling on a busy 2-core host
    assert 0 <= lost_s <= FLUSH_S + 1 / rate_hz + 0.25, lost_s
