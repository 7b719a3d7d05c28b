"""The engine in one process: delivery, policies, delays, timers, failures, determinism."""

from __future__ import annotations

import textwrap

from ultrafine.runtime.execution.engine import ProcessEngine
from ultrafine.runtime.execution.runner import run_graph
from ultrafine.runtime.loading.loader import load_graph


def graph_from(tmp_path, text: str, **kwargs):
    path = tmp_path / "g.yaml"
    path.write_text(textwrap.dedent(text))
    return load_graph(path, **kwargs)


def run_engine(tmp_path, text: str, **kwargs) -> ProcessEngine:
    engine = ProcessEngine(graph_from(tmp_path, text, **kwargs), "main", tmp_path / "run")
    engine.run()
    return engine


CHAIN = """\
duration_s: 1.0
blocks:
  - {name: src, type: SineSource, params: {rate_hz: 100, noise_std: 0.5}}
  - {name: rec, type: 'tests_blocks:Recorder'}
connections:
  - {from: src.out, to: rec.inp EDGE}
"""


def test_timer_ticks_at_nominal_times_over_half_open_duration(tmp_path):
    engine = run_engine(tmp_path, CHAIN.replace(" EDGE", ""))
    seen = engine.blocks["rec"].seen
    assert len(seen) == 100  # [0, 1 s) at 100 Hz
    assert [t for _, t, _ in seen] == [k * 10_000 for k in range(100)]
    assert all(now == t for now, t, _ in seen)  # in-memory edges deliver at the same time
    assert engine.report()["graph_time_s"] == 1.0


def test_non_integer_periods_do_not_drift(tmp_path):
    text = CHAIN.replace(" EDGE", "").replace("rate_hz: 100", "rate_hz: 120")
    seen = run_engine(tmp_path, text).blocks["rec"].seen
    assert len(seen) == 120
    assert seen[-1][1] == round(119 * 1e6 / 120)


def test_delay_shifts_delivery_in_graph_time(tmp_path):
    seen = run_engine(tmp_path, CHAIN.replace(" EDGE", ", delay_ms: 2.5")).blocks["rec"].seen
    assert all(now - t == 2500 for now, t, _ in seen)


def test_queue_capacity_drops_and_counts(tmp_path):
    text = """\
    duration_s: 1.0
    blocks:
      - {name: burst, type: 'tests_blocks:Burst', params: {rate_hz: 10, n: 5}}
      - {name: rec, type: 'tests_blocks:Recorder'}
    connections:
      - {from: burst.out, to: rec.inp, capacity: 3}
    """
    engine = run_engine(tmp_path, text)
    assert [v for _, _, v in engine.blocks["rec"].seen[:3]] == [0.0, 1.0, 2.0]
    counters = engine.report()["edges"]["burst.out -> rec.inp"]
    assert counters["delivered"] == 30 and counters["dropped"] == 20


def test_latest_policy_keeps_only_the_newest(tmp_path):
    text = """\
    duration_s: 1.0
    blocks:
      - {name: burst, type: 'tests_blocks:Burst', params: {rate_hz: 10, n: 5}}
      - {name: rec, type: 'tests_blocks:Recorder'}
    connections:
      - {from: burst.out, to: rec.inp, policy: latest}
    """
    engine = run_engine(tmp_path, text)
    assert [v for _, _, v in engine.blocks["rec"].seen] == [4.0] * 10
    assert engine.report()["edges"]["burst.out -> rec.inp"]["superseded"] == 40


def test_max_age_drops_stale_messages(tmp_path):
    text = CHAIN.replace(" EDGE", ", policy: latest, max_age_ms: 1.0, delay_ms: 2.0")
    engine = run_engine(tmp_path, text)
    assert engine.blocks["rec"].seen == []
    assert engine.report()["edges"]["src.out -> rec.inp"]["stale"] == 100


def test_hold_updates_latest_without_calling_the_handler(tmp_path):
    engine = run_engine(tmp_path, CHAIN.replace(" EDGE", ", hold: true"))
    rec = engine.blocks["rec"]
    assert rec.seen == []
    assert rec.inp.latest is not None and rec.inp.latest.t_us == 990_000
    assert rec.inp.count == 100


def test_feedback_loop_settles_at_the_proportional_steady_state(tmp_path, repo):
    graph = load_graph(repo / "graphs" / "demo-feedback.yaml", {"kp": 4.0})
    outcome = run_graph(graph, tmp_path / "run", quiet=True)
    assert outcome.exit_code == 0
    metrics = (tmp_path / "run" / "metrics.json").read_text()
    import json

    m = json.loads(metrics)
    assert abs(m["tracking_error_mean"] - 1 / (1 + 4.0)) < 1e-6


def test_same_seed_gives_byte_identical_outputs(tmp_path, repo):
    text = """\
    seed: 5
    duration_s: 2.0
    blocks:
      - {name: src, type: SineSource, params: {rate_hz: 500, noise_std: 1.0}}
      - {name: g, type: Gain, params: {k: 3}}
      - {name: csv, type: CsvWriter}
      - {name: stats, type: SignalStats}
    connections:
      - {from: src.out, to: g.inp}
      - {from: g.out, to: [csv.inp, stats.inp]}
    """
    outputs = []
    for i, seed in enumerate((None, None, 6)):
        graph = graph_from(tmp_path, text, seed=seed)
        out = tmp_path / f"run{i}"
        assert run_graph(graph, out, quiet=True).exit_code == 0
        outputs.append(((out / "metrics.json").read_bytes(), (out / "signal.csv").read_bytes()))
    assert outputs[0] == outputs[1]
    assert outputs[0][0] != outputs[2][0] and outputs[0][1] != outputs[2][1]


def test_rng_streams_differ_between_blocks(tmp_path):
    text = """\
    duration_s: 0.1
    blocks:
      - {name: a, type: SineSource, params: {amplitude: 0, noise_std: 1}}
      - {name: b, type: SineSource, params: {amplitude: 0, noise_std: 1}}
      - {name: ra, type: 'tests_blocks:Recorder'}
      - {name: rb, type: 'tests_blocks:Recorder'}
    connections:
      - {from: a.out, to: ra.inp}
      - {from: b.out, to: rb.inp}
    """
    engine = run_engine(tmp_path, text)
    assert engine.blocks["ra"].seen != engine.blocks["rb"].seen


def test_handler_exception_fails_the_run_by_name(tmp_path, capsys):
    text = """\
    duration_s: 1.0
    blocks:
      - {name: src, type: SineSource}
      - {name: bad, type: 'tests_blocks:Fail', params: {at_s: 0.5}}
      - {name: stats, type: SignalStats}
    connections:
      - {from: src.out, to: [bad.inp, stats.inp]}
    """
    outcome = run_graph(graph_from(tmp_path, text), tmp_path / "run", quiet=True)
    assert outcome.exit_code == 1
    assert outcome.run["status"] == "failed"
    assert (
        "block 'bad' failed in check: ZeroDivisionError: injected failure"
        in outcome.run["problems"]
    )
    assert "ZeroDivisionError" in capsys.readouterr().err
    # what was measured until then is kept
    import json

    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert 45 <= metrics["signal_count"] <= 55


def test_stop_graph_ends_the_run_early(tmp_path):
    text = """\
    duration_s: 10.0
    blocks:
      - {name: src, type: SineSource}
      - {name: stop, type: 'tests_blocks:StopAt', params: {at_s: 0.25}}
    connections:
      - {from: src.out, to: stop.inp}
    """
    engine = run_engine(tmp_path, text)
    assert engine.report()["graph_time_s"] == 0.25
    assert "asked to stop" in engine.report()["stop_reason"]


def test_what_was_sent_before_a_stop_is_still_delivered(tmp_path):
    # the stop comes from the first of the source's two receivers, in the handling of the
    # very sample the second has yet to get: that sample still reaches it
    text = """\
    duration_s: 10.0
    blocks:
      - {name: src, type: SineSource, params: {rate_hz: 100}}
      - {name: stop, type: 'tests_blocks:StopAt', params: {at_s: 0.25}}
      - {name: rec, type: 'tests_blocks:Recorder'}
    connections:
      - {from: src.out, to: [stop.inp, rec.inp]}
    """
    engine = run_engine(tmp_path, text)
    seen = [t for _, t, _ in engine.blocks["rec"].seen]
    assert "asked to stop" in engine.report()["stop_reason"]
    assert len(seen) == 26 and seen[-1] == 250_000  # 0, 10, ..., 250 ms: the last one too


def test_run_json_has_block_timing_and_versions(tmp_path):
    graph = graph_from(tmp_path, CHAIN.replace(" EDGE", ""))
    run = run_graph(graph, tmp_path / "run", quiet=True).run
    assert run["graph_time_s"] == 1.0 and run["wall_s"] > 0
    assert run["realtime_factor"] == run["graph_time_s"] / run["wall_s"]
    rec = run["blocks"]["rec"]
    assert rec["calls"] == 100 and 0 < rec["median_ms"] <= rec["p99_ms"]
    assert abs(sum(b["share"] for b in run["blocks"].values()) - 1.0) < 1e-9
    assert {"python", "numpy", "eclipse-zenoh"} <= set(run["versions"])
    assert run["seed"] == 0 and run["graph"]["blocks"][0]["params"]["rate_hz"] == 100.0


def test_realtime_timer_holds_its_rate_and_reports_a_blocking_handler(tmp_path, capsys):
    text = """\
    clock: realtime
    duration_s: 1.5
    blocks:
      - {name: src, type: SineSource, params: {rate_hz: 50}}
      - {name: slow, type: 'tests_blocks:Fail', params: {at_s: 1.0, how: hang}}
      - {name: rec, type: 'tests_blocks:Recorder'}
    connections:
      - {from: src.out, to: [slow.inp, rec.inp]}
    """
    graph = graph_from(tmp_path, text)
    run = run_graph(graph, tmp_path / "run", quiet=True, handler_deadline_ms=100).run
    err = capsys.readouterr().err
    assert "block 'slow' handler check has been running for" in err
    assert run["blocks"]["slow"]["blocked_reports"] >= 1
    # each 0.5 s hang makes the 50 Hz timer skip ticks rather than burst
    assert run["blocks"]["src"]["cycle_slips"] >= 10
    assert run["blocks"]["src"]["calls"] < 75 - 10
