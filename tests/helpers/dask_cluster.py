"""A real Dask cluster for the sweep tests: a ``dask scheduler`` and ``dask worker``
processes (no nanny: a killed worker stays dead), optionally inside a network namespace."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

BIN = Path(sys.executable).parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class DaskCluster:
    """Scheduler on ``host:port`` and ``workers`` single-threaded workers; ``prefix`` runs
    them in a namespace (``ip netns exec NS``)."""

    def __init__(self, logs: Path, workers: int = 2, host: str = "127.0.0.1",
                 prefix: list[str] | None = None, tls: dict[str, list[str]] | None = None,
                 ) -> None:  # fmt: skip
        """``tls``: the ``--tls-*`` flags of the scheduler and of the workers, by role."""
        self.prefix, self.logs = list(prefix or []), logs
        tls = tls or {}
        self.address = f"{'tls' if tls else 'tcp'}://{host}:{free_port()}"
        self.procs: list[subprocess.Popen] = []
        port = self.address.rsplit(":", 1)[1]
        dask = str(BIN / "dask")
        self.scheduler = self._start(
            "scheduler",
            [dask, "scheduler", "--host", host, "--port", port, "--no-dashboard",
             *tls.get("scheduler", [])],
        )  # fmt: skip
        self._wait_for("scheduler", r"Scheduler at:")
        worker = [dask, "worker", self.address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                  *tls.get("worker", [])]  # fmt: skip
        self.workers = [
            self._start(f"worker{i}", [*worker, "--name", f"w{i}"]) for i in range(workers)
        ]
        for i in range(workers):
            self._wait_for(f"worker{i}", r"Registered to:")

    def _start(self, name: str, cmd: list[str]) -> subprocess.Popen:
        log = open(self.logs / f"{name}.log", "w")  # noqa: SIM115 - closed with the process
        proc = subprocess.Popen(self.prefix + cmd, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)  # fmt: skip
        self.procs.append(proc)
        return proc

    def _wait_for(self, name: str, pattern: str, timeout_s: float = 60.0) -> None:
        deadline = time.monotonic() + timeout_s
        path = self.logs / f"{name}.log"
        while time.monotonic() < deadline:
            if re.search(pattern, path.read_text()):
                return
            time.sleep(0.1)
        raise TimeoutError(f"dask {name} did not start: {path.read_text()[-2000:]}")

    def kill_worker(self, i: int) -> None:
        """SIGKILL worker ``i`` (and whatever it runs: its process group)."""
        os.killpg(self.workers[i].pid, signal.SIGKILL)
        self.workers[i].wait(timeout=10)

    def close(self) -> None:
        for proc in reversed(self.procs):
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGTERM)
                    proc.wait(timeout=10)
                except (ProcessLookupError, subprocess.TimeoutExpired):
                    os.killpg(proc.pid, signal.SIGKILL)
