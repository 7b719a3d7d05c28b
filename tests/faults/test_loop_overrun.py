"""Fault row 11: a loop overrun (load, a GC pause) in a real-time run. A handler that
stalls for 300 ms at a time makes the 20 Hz timer skip ticks instead of queueing them
(counted as cycle slips), the estimates that arrive late are dropped by the PID (held,
counted in ``pid_stale_estimates``), and control resumes with the first fresh estimate.
Bounds are loose for a loaded machine but each assertion can fail."""

from __future__ import annotations

import textwrap

from ultrafine.blocks.control.pid import PointingPid
from ultrafine.blocks.messages.perception import FilterState
from ultrafine.runtime.execution.engine import ProcessEngine
from ultrafine.runtime.execution.harness import BlockHarness
from ultrafine.runtime.loading.loader import load_graph

GRAPH = """\
clock: realtime
duration_s: 2.0
blocks:
  - {name: src, type: 'fault_blocks:Estimates', params: {rate_hz: 20}}
  - {name: stall, type: 'fault_blocks:Stall', params: {at_s: 0.5, until_s: 1.2, pause_ms: 300}}
  - {name: pid, type: PointingPid, params: {kp: 0.5, max_age_ms: 150}}
connections:
  - {from: src.out, to: stall.inp}
  - {from: stall.out, to: pid.estimate}
"""


def test_an_overrun_skips_ticks_drops_stale_estimates_and_recovers(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text(textwrap.dedent(GRAPH))
    engine = ProcessEngine(load_graph(path), "main", tmp_path / "run")
    sent: list[int] = []
    engine.blocks["pid"]._outputs["command"].connect(lambda c: sent.append(c.t_us))
    engine.run()
    report = engine.report()
    slips = report["cycle_slips"].get("src", 0)
    assert slips >= 3  # ~0.7 s of stalls: the 20 Hz timer skipped, did not burst
    assert report["histograms"]["src"]["calls"] < 40 - 3  # 2 s at 20 Hz, minus the slips
    stale = engine.metrics["pid_stale_estimates"]
    assert stale >= 1 and engine.blocks["pid"].stale == stale
    assert any("old: held" in w for w in engine.warnings)
    assert [t for t in sent if 1.4e6 <= t], "control resumed after the stalls"


def test_a_stale_estimate_holds_the_target_exactly():
    """Virtual time, exact: an estimate older than max_age_ms on arrival moves nothing."""
    h = BlockHarness(PointingPid, {"kp": 1.0, "max_age_ms": 100.0})
    h.feed("estimate", FilterState(t_us=0, valid=True, x_px=1.0, state="tracking"), at_us=0)
    assert len(h.outputs["command"]) == 1
    target = h.outputs["command"][-1].x_um
    late = FilterState(t_us=100_000, valid=True, x_px=5.0, state="tracking")
    h.feed("estimate", late, at_us=200_001)  # 100.001 ms old
    assert len(h.outputs["command"]) == 1 and h.block.stale == 1
    assert h.metrics["block_stale_estimates"] == 1
    fresh = FilterState(t_us=300_000, valid=True, x_px=5.0, state="tracking")
    h.feed("estimate", fresh, at_us=300_000 + 100_000)  # exactly max_age: taken
    assert len(h.outputs["command"]) == 2 and h.outputs["command"][-1].x_um != target
