"""``ultrafine sweep``: a grid of vars x seeds of any graph, on local processes or on a real
Dask cluster (a scheduler and two workers started here); the same metrics wherever it runs,
nothing lost when a worker is killed mid-sweep, a bad point failing alone."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "helpers"))
from dask_cluster import DaskCluster  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
GRAPH = str(ROOT / "graphs" / "sim-open-loop.yaml")
CLI = [sys.executable, "-m", "ultrafine.tools.cli", "sweep"]
# the target's sweep (noise x trajectory), cut to 2 runs of 1 s here: its 8 runs of 3 s
# (2 seeds) gave the same metrics locally and on the cluster too (docs/sweep.md)
GRID = ["--grid", "noise=1e-9,1e-8", "--grid", "trajectory=circle", "--set",
        "duration_s=1.0"]  # fmt: skip
# a cheap graph for what does not need the pointing system: a sine, a gain, statistics
DEMO = [str(ROOT / "graphs" / "demo-one-process.yaml"), "--set", "duration_s=0.5"]


def sweep(out: Path, *args: str, graph: list[str] | None = None) -> subprocess.CompletedProcess:
    cmd = CLI + (graph or [GRAPH, *GRID]) + ["--out", str(out), "--cache", str(out.parent / "c")]
    return subprocess.run(cmd + list(args), capture_output=True, text=True, timeout=300)


def runs(out: Path) -> list[dict]:
    return json.loads((out / "results.json").read_text())["runs"]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    c = DaskCluster(tmp_path_factory.mktemp("dask"), workers=2)
    yield c
    c.close()


def test_the_cluster_gives_the_metrics_of_the_local_run(tmp_path, cluster):
    local = sweep(tmp_path / "local", "--jobs", "2", "--no-cache")
    remote = sweep(tmp_path / "remote", "--cluster", cluster.address, "--no-cache")
    assert local.returncode == 0 and remote.returncode == 0, remote.stderr
    got = runs(tmp_path / "local")
    assert len(got) == 2 and {r["status"] for r in got} == {"ok"}
    assert {(r["vars"]["noise"], r["vars"]["trajectory"], r["seed"]) for r in got} == {
        (1e-9, "circle", 1), (1e-8, "circle", 1)}
    rows = list(csv.DictReader(open(tmp_path / "local" / "results.csv")))
    assert len(rows) == 2 and {"noise", "trajectory", "seed", "rmse_arcsec"} <= set(rows[0])
    report = (tmp_path / "local" / "report.md").read_text()
    assert "| noise | trajectory | runs | failed |" in report and "`rmse_arcsec`" in report
    assert " ± " in report and (tmp_path / "local" / "rmse_arcsec.png").stat().st_size > 1000
    assert "left ~" in local.stderr  # the progress line with the time left
    key = lambda r: (r["vars"]["noise"], r["vars"]["trajectory"], r["seed"])  # noqa: E731
    a, b = sorted(runs(tmp_path / "local"), key=key), sorted(runs(tmp_path / "remote"), key=key)
    assert [r["metrics"] for r in a] == [r["metrics"] for r in b]
    assert all(r["metrics"]["rmse_arcsec"] > 0 for r in a)


def test_a_rerun_comes_from_the_cache_and_a_bad_point_fails_alone(tmp_path, cluster):
    demo = [*DEMO, "--grid", "rate_hz=50.0,100.0"]
    first = sweep(tmp_path / "a", "--cluster", cluster.address, graph=demo)
    assert first.returncode == 0, first.stderr
    again = sweep(tmp_path / "b", "--jobs", "2", graph=demo)
    assert again.returncode == 0 and all(r["cached"] for r in runs(tmp_path / "b"))
    metrics = [[r["metrics"] for r in runs(tmp_path / d)] for d in "ab"]
    assert metrics[0] == metrics[1]
    bad = sweep(tmp_path / "c", "--jobs", "2", graph=[*DEMO, "--grid", "rate_hz=50.0,-1.0"])
    assert bad.returncode == 1
    status = {r["vars"]["rate_hz"]: r["status"] for r in runs(tmp_path / "c")}
    assert status == {50.0: "ok", -1.0: "failed"}
    assert "rate_hz" in (tmp_path / "c" / "report.md").read_text().split("## Failed runs")[1]


def test_a_worker_killed_mid_sweep_loses_nothing(tmp_path, cluster):
    """The last test of the shared cluster: it kills one of its two workers."""
    out = tmp_path / "out"
    args = CLI + [GRAPH, "--grid", "noise=1e-9,1e-8,1e-7", "--set",
                  "duration_s=1.0", "--cluster", cluster.address, "--out", str(out),
                  "--no-cache"]  # fmt: skip
    log = tmp_path / "sweep.log"
    with open(log, "w") as err:
        proc = subprocess.Popen(args, stderr=err, stdout=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    while "1/3 runs" not in log.read_text() and time.monotonic() < deadline:
        assert proc.poll() is None, log.read_text()
        time.sleep(0.05)
    cluster.kill_worker(0)  # mid-sweep: it was running one of the two left, or idle
    assert proc.wait(timeout=300) == 0, log.read_text()
    got = runs(out)
    assert len(got) == 3 and {r["status"] for r in got} == {"ok"}, got


def test_the_cluster_on_another_host(tmp_path):
    """The scheduler and workers in one network namespace, the sweep in another."""
    try:
        from ultrafine.runtime.hosts.netns import VethPair

        pair = VethPair()
    except (OSError, subprocess.SubprocessError) as exc:
        pytest.skip(f"network namespaces cannot be made here: {exc}")
    try:
        c = DaskCluster(tmp_path, workers=2, host=pair.ip[1], prefix=pair.exec_prefix(1))
        try:
            out = tmp_path / "out"
            args = [*DEMO, "--grid", "rate_hz=50.0,100.0", "--seeds", "2",
                    "--cluster", c.address, "--out", str(out), "--no-cache"]  # fmt: skip
            done = subprocess.run(pair.exec_prefix(0) + CLI + args, capture_output=True,
                                  text=True, timeout=300)  # fmt: skip
            assert done.returncode == 0, done.stderr
            assert c.address.startswith(f"tcp://{pair.ip[1]}:")
            assert len(runs(out)) == 4 and {r["status"] for r in runs(out)} == {"ok"}
        finally:
            c.close()
    finally:
        pair.close()


def test_the_cluster_over_mutual_tls(tmp_path):
    """docs/sweep.md's TLS set-up: a client with the mission's certificate runs; one without
    a TLS configuration, or with a stranger's certificate, is refused with a clear error."""
    from certs import have_openssl, make_certs

    if not have_openssl():
        pytest.skip("openssl is not installed")
    d = make_certs(tmp_path)
    flags = lambda name: ["--tls-ca-file", str(d / "ca.pem"), "--tls-cert",  # noqa: E731
                          str(d / f"{name}.pem"), "--tls-key", str(d / f"{name}.key")]  # fmt: skip
    c = DaskCluster(tmp_path, workers=1, tls={"scheduler": flags("desktop"),
                                              "worker": flags("jetson-controller")})  # fmt: skip
    try:
        demo = [*DEMO, "--grid", "rate_hz=50.0", "--cluster", c.address, "--no-cache"]

        def client(cert: str | None) -> subprocess.CompletedProcess:
            env = {k: v for k, v in os.environ.items() if not k.startswith("DASK_")}
            if cert:
                prefix = "DASK_DISTRIBUTED__COMM__"
                env |= {prefix + "REQUIRE_ENCRYPTION": "True",
                        prefix + "TLS__CA_FILE": str(d / "ca.pem"),
                        prefix + "TLS__CLIENT__CERT": str(d / f"{cert}.pem"),
                        prefix + "TLS__CLIENT__KEY": str(d / f"{cert}.key")}  # fmt: skip
            cmd = CLI + demo + ["--out", str(tmp_path / (cert or "none"))]
            return subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)

        ok = client("jetson-gateway")
        assert ok.returncode == 0, ok.stderr
        assert {r["status"] for r in runs(tmp_path / "jetson-gateway")} == {"ok"}
        bare = client(None)
        assert bare.returncode == 1 and "needs Dask's TLS configuration" in bare.stderr
        stranger = client("foreigner")
        assert stranger.returncode == 1 and "cannot reach the Dask scheduler" in stranger.stderr
        assert "SSL" in stranger.stderr  # refused in the handshake: its CA is not ours
    finally:
        c.close()
