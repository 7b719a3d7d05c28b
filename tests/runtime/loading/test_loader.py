"""Graph validation: every error kind, reported with file and line, all at once."""

from __future__ import annotations

import textwrap

import pytest

from ultrafine.runtime.loading.loader import GraphError, load_graph

GOOD = """\
name: g
clock: virtual
seed: 3
duration_s: 1.0
vars:
  k: 2.0
  shape: {default: sine, choices: [sine, step]}
blocks:
  - name: src
    type: SineSource
    params: {rate_hz: 100}
  - name: gain
    type: Gain
    params: {k: "${k}"}
  - name: stats
    type: SignalStats
connections:
  - {from: src.out, to: gain.inp}
  - {from: gain.out, to: stats.inp}
"""


def problems(tmp_path, text: str, **kwargs) -> list[str]:
    path = tmp_path / "g.yaml"
    path.write_text(textwrap.dedent(text))
    with pytest.raises(GraphError) as info:
        load_graph(path, **kwargs)
    return [str(p) for p in info.value.problems]


def test_good_graph_resolves_vars_and_defaults(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text(GOOD)
    graph = load_graph(path)
    assert graph.blocks["gain"].params == {"k": 2.0}
    assert graph.blocks["src"].params["freq_hz"] == 1.0
    assert graph.seed == 3 and graph.duration_s == 1.0 and graph.clock == "virtual"
    assert [e.label for e in graph.edges] == ["src.out -> gain.inp", "gain.out -> stats.inp"]


def test_overrides_of_vars_and_block_params(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text(GOOD)
    graph = load_graph(path, {"k": 5, "src.freq_hz": 3.5}, seed=11, duration_s=2)
    assert graph.blocks["gain"].params["k"] == 5.0
    assert graph.blocks["src"].params["freq_hz"] == 3.5
    assert graph.seed == 11 and graph.duration_s == 2.0


def test_exponent_floats_without_dot_are_numbers(tmp_path):
    text = GOOD.replace("k: 2.0", "k: 1e-8")
    path = tmp_path / "g.yaml"
    path.write_text(text)
    assert load_graph(path).blocks["gain"].params["k"] == 1e-8


def test_bad_yaml_gives_line_and_column(tmp_path):
    (msg,) = problems(tmp_path, "blocks:\n  - name: a\n    type: [unclosed\n")
    assert msg.startswith(f"{tmp_path / 'g.yaml'}:")
    assert "bad YAML" in msg and "column" in msg
    assert msg.split(":")[1] in ("3", "4")


def test_unknown_block_type_suggests(tmp_path):
    (msg,) = problems(tmp_path, GOOD.replace("type: Gain", "type: Gian"))
    assert msg.endswith(":13: block 'gain': unknown block type 'Gian' (did you mean 'Gain'?)")


def test_unknown_ports_name_the_ports(tmp_path):
    text = GOOD.replace("to: gain.inp", "to: gain.input").replace("from: gain.out", "from: gain.ot")
    msgs = problems(tmp_path, text)
    assert any(":18: block 'gain' (Gain) has no input 'input'" in m and "'inp'" in m for m in msgs)
    assert any(
        ":19: block 'gain' (Gain) has no output 'ot' (did you mean 'out'?)" in m for m in msgs
    )


def test_port_type_mismatch_names_both_types(tmp_path):
    extra = (
        "  - {name: plant, type: FirstOrderPlant}\n"
        "  - {name: txt, type: 'tests_blocks:TextSource'}\n"
    )
    text = GOOD.replace("blocks:\n", "blocks:\n" + extra) + "  - {from: txt.out, to: plant.u}\n"
    (msg,) = problems(tmp_path, text)
    assert msg.endswith(":22: type mismatch: txt.out carries Text but plant.u expects Scalar")


def test_duplicate_block_name(tmp_path):
    text = GOOD.replace(
        "  - name: stats\n    type: SignalStats", "  - name: gain\n    type: SignalStats"
    )
    msgs = problems(tmp_path, text)
    assert any(":15: duplicate block name 'gain' (first defined at line 12)" in m for m in msgs)


def test_required_input_not_connected(tmp_path):
    text = GOOD.replace("  - {from: gain.out, to: stats.inp}\n", "")
    (msg,) = problems(tmp_path, text)
    assert msg.endswith(":15: required input stats.inp (Scalar) is not connected")


def test_unknown_and_ill_typed_parameters(tmp_path):
    text = GOOD.replace("params: {rate_hz: 100}", "params: {rate_hz: fast, freq_hx: 2}")
    msgs = problems(tmp_path, text)
    assert any("parameter 'rate_hz': expected a number, got 'fast' (str)" in m for m in msgs)
    assert any("has no parameter 'freq_hx' (did you mean 'freq_hz'?)" in m for m in msgs)


def test_out_of_range_value_with_unit(tmp_path):
    (msg,) = problems(tmp_path, GOOD.replace("rate_hz: 100", "rate_hz: -5"))
    assert msg.endswith(":11: block 'src': parameter 'rate_hz': -5.0 Hz must be greater than 0 Hz")


def test_unknown_var_reference_and_override(tmp_path):
    msgs = problems(tmp_path, GOOD.replace("${k}", "${kk}"), overrides={"shpe": "step"})
    assert any(":14: unknown var ${kk} (did you mean 'k'?)" in m for m in msgs)
    assert any("--set shpe: the graph has no var 'shpe' (did you mean 'shape'?)" in m for m in msgs)


def test_ill_typed_var_override_and_bad_choice(tmp_path):
    msgs = problems(tmp_path, GOOD, overrides={"k": "big", "shape": "circle"})
    assert any("--set k='big': var 'k' is a float (default 2.0), got str" in m for m in msgs)
    assert any("var 'shape' = 'circle' is not one of sine, step" in m for m in msgs)


def test_unknown_block_in_param_override(tmp_path):
    (msg,) = problems(tmp_path, GOOD, overrides={"gian.k": 3})
    assert "--set gian.k: the graph has no block 'gian' (did you mean 'gain'?)" in msg


def test_algebraic_loop_names_the_blocks(tmp_path):
    text = """\
    duration_s: 1.0
    blocks:
      - {name: ref, type: StepSource}
      - {name: err, type: Difference}
      - {name: ctl, type: Gain}
      - {name: act, type: Gain}
    connections:
      - {from: ref.out, to: err.reference}
      - {from: err.out, to: ctl.inp}
      - {from: ctl.out, to: act.inp}
      - {from: act.out, to: err.measurement}
    """
    (msg,) = problems(tmp_path, text)
    assert "algebraic loop through blocks act -> err -> ctl -> act" in msg
    assert msg.split(":")[1] == "4"
    # a delay or a hold on any edge of the cycle makes it legal
    for fix in ("delay_ms: 1.0", "hold: true"):
        path = tmp_path / "ok.yaml"
        path.write_text(
            textwrap.dedent(text).replace("to: err.measurement}", f"to: err.measurement, {fix}}}")
        )
        load_graph(path)


def test_edge_policy_errors(tmp_path):
    text = GOOD.replace(
        "{from: src.out, to: gain.inp}",
        "{from: src.out, to: gain.inp, policy: newest, capacity: 0}",
    ).replace("{from: gain.out, to: stats.inp}", "{from: gain.out, to: stats.inp, max_age_ms: 5}")
    msgs = problems(tmp_path, text)
    assert any("policy must be queue or latest, got 'newest'" in m for m in msgs)
    assert any("capacity must be a positive int, got 0" in m for m in msgs)
    assert any(":19: max_age_ms applies to policy: latest only" in m for m in msgs)


def test_unknown_keys_suggest(tmp_path):
    msgs = problems(
        tmp_path, GOOD.replace("seed: 3", "sed: 3").replace("    params: {k", "    param: {k")
    )
    assert any(":3: unknown key 'sed' in the graph (did you mean 'seed'?)" in m for m in msgs)
    assert any(":14: unknown key 'param' in a block (did you mean 'params'?)" in m for m in msgs)


def test_duplicate_yaml_keys_are_reported(tmp_path):
    (msg,) = problems(tmp_path, GOOD.replace("seed: 3\n", "seed: 3\nseed: 4\n"))
    assert msg.endswith(":4: duplicate key 'seed'")


def test_virtual_clock_with_several_processes(tmp_path):
    text = GOOD.replace("    type: Gain\n", "    type: Gain\n    process: other\n")
    (msg,) = problems(tmp_path, text)
    assert ":2: clock: virtual runs in one process" in msg and "main, other" in msg


def test_all_problems_reported_at_once_sorted_by_line(tmp_path):
    text = GOOD.replace("type: Gain", "type: Nope").replace("rate_hz: 100", "rate_hz: 0")
    text = text.replace("seed: 3", "seed: -1")
    msgs = problems(tmp_path, text)
    assert len(msgs) >= 3
    lines = [int(m.split(":")[1]) for m in msgs]
    assert lines == sorted(lines)


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(GraphError) as info:
        load_graph(tmp_path / "absent.yaml")
    assert str(info.value).endswith("absent.yaml: cannot read graph: No such file or directory")


def test_user_block_by_module_path(tmp_path):
    text = GOOD.replace("type: Gain", "type: 'no_such_module:Thing'")
    (msg,) = problems(tmp_path, text)
    assert "unknown block type 'no_such_module:Thing': No module named 'no_such_module'" in msg


def test_virtual_time_with_timers_needs_a_duration(tmp_path):
    (msg,) = problems(tmp_path, GOOD.replace("duration_s: 1.0\n", ""))
    assert "blocks src run timers, so a virtual-time run would never end" in msg
    path = tmp_path / "g.yaml"
    assert load_graph(path, duration_s=2.0).duration_s == 2.0


REPLAY = """\
vars:
  gain: {default: 2.0, min: 0}
  events: {default: null, doc: "the file"}
blocks:
  - {name: src, type: EventFileSource, params: {path: "${events}"}}
  - {name: src2, type: SineSource, params: {rate_hz: 100, amplitude: "${gain}"}}
  - {name: gain, type: Gain, params: {k: "${gain}"}}
connections:
  - {from: src2.out, to: gain.inp}
"""


def test_a_var_that_feeds_a_required_param_must_be_given(tmp_path):
    for sets in ({}, {"events": ""}, {"events": "  "}):
        got = problems(tmp_path, REPLAY, overrides=sets)
        assert got == [
            f"{tmp_path / 'g.yaml'}:3: var 'events' must be given (block 'src' needs it as "
            "'path'): set it with --set events=VALUE -- the file"
        ]


def test_a_required_var_must_be_given_even_if_nothing_needs_it(tmp_path):
    text = GOOD.replace("  k: 2.0\n", "  k: 2.0\n  who: {default: null, required: true}\n")
    got = problems(tmp_path, text)
    assert got == [f"{tmp_path / 'g.yaml'}:7: var 'who' must be given: set it with --set who=VALUE"]
    assert load_graph(tmp_path / "g.yaml", {"who": "me"}).vars["who"] == "me"


def test_a_required_param_given_blank_is_an_error_at_the_param(tmp_path):
    text = REPLAY.replace('path: "${events}"', 'path: ""')
    got = problems(tmp_path, text)
    assert got == [f"{tmp_path / 'g.yaml'}:5: block 'src': parameter 'path': is required and "
                   "was not given (null or empty)"]  # fmt: skip


def test_a_bad_var_is_reported_once_not_again_for_each_param_it_feeds(tmp_path):
    (tmp_path / "e.raw").write_bytes(b"% evt 3.0\n% format EVT3;height=720;width=1280\n% end\n")
    got = problems(tmp_path, REPLAY, overrides={"gain": -1.0, "events": str(tmp_path / "e.raw")})
    assert got == [f"{tmp_path / 'g.yaml'}:2: var 'gain' = -1.0 is out of range (min 0)"]
