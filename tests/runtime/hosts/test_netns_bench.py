"""``ultrafine bench link --quick`` across a real veth pair: it runs and its numbers are sane."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ultrafine.runtime.hosts.netns import VethPair

pytestmark = pytest.mark.slow


def test_bench_link_measures_latency_and_throughput(tmp_path):
    try:
        VethPair().close()
    except (OSError, subprocess.SubprocessError) as exc:
        pytest.skip(f"no network namespaces here: {exc}")
    out = tmp_path / "link.json"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "ultrafine.tools.cli",
            "bench",
            "link",
            "--quick",
            "--json",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "veth, small msg, p50" in r.stdout
    data = json.loads(out.read_text())
    m = data["measurements"]
    assert 0 < m["small_p50_us"] <= m["small_p99_us"] < 1e6
    assert m["events_mb_s"] > 1 and m["events_mev_s"] == pytest.approx(m["events_mb_s"] / 13)
    assert data["counts"]["small_received"] == data["counts"]["small_sent"] > 1000
