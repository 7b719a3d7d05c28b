"""Vars left at auto, filled in by the graph's derive: rule (runtime/loading/derive.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ultrafine.runtime.loading.loader import GraphError, load_graph

GRAPH = """\
name: g
clock: virtual
duration_s: 0.05
vars:
  k: 2.0
  m: {{default: auto, min: 0, doc: "twice k unless given"}}
{derive}
blocks:
  - {{name: src, type: SineSource, params: {{rate_hz: 100}}}}
  - {{name: gain, type: Gain, params: {{k: "${{m}}"}}}}
  - {{name: stats, type: SignalStats}}
connections:
  - {{from: src.out, to: gain.inp}}
  - {{from: gain.out, to: stats.inp}}
"""


@pytest.fixture(autouse=True)
def _rules_importable(monkeypatch):
    monkeypatch.syspath_prepend(str(Path(__file__).parent))  # derive_rules.py


def _graph(tmp_path, derive="derive: derive_rules:double_k"):
    p = tmp_path / "g.yaml"
    p.write_text(GRAPH.format(derive=derive))
    return p


def test_an_auto_var_takes_the_rules_value_and_a_given_one_is_kept(tmp_path):
    g = load_graph(_graph(tmp_path), {"k": 3.0})
    assert g.vars["m"] == 6.0 and g.blocks["gain"].params["k"] == 6.0
    assert g.derived == {"m": 6.0} and g.warnings == []
    g = load_graph(_graph(tmp_path), {"k": 3.0, "m": 1})
    assert g.blocks["gain"].params["k"] == 1 and g.derived == {}
    assert g.resolved()["derived"] == {}


def test_the_rules_warnings_name_the_graph_and_its_line(tmp_path):
    g = load_graph(_graph(tmp_path), {"k": 11.0})
    assert g.warnings == [f"{tmp_path / 'g.yaml'}:7: k 11 is above 10"]
    assert g.resolved()["warnings"] == g.warnings


@pytest.mark.parametrize(
    ("derive", "message"),
    [
        ("", "var 'm' is 'auto', but the graph has no derive: rule to fill it in"),
        ("derive: derive_rules:gives_nothing", "derive_rules:gives_nothing gives no value"),
        ("derive: derive_rules:not_derived", "returned dict, not Derived"),
        ("derive: derive_rules:missing", "derive: cannot load derive_rules:missing"),
        ("derive: no_such_module_here:f", "derive: cannot load no_such_module_here:f"),
        ("derive: double_k", "derive: must be package.module:function"),
    ],
)
def test_a_rule_that_cannot_fill_the_auto_vars_is_one_graph_error(tmp_path, derive, message):
    with pytest.raises(GraphError) as err:
        load_graph(_graph(tmp_path, derive))
    problems = [str(p) for p in err.value.problems]
    assert len(problems) == 1 and message in problems[0], problems


def test_a_value_the_rule_refuses_is_an_error_on_the_derive_line(tmp_path):
    with pytest.raises(GraphError) as err:
        load_graph(_graph(tmp_path), {"k": -1.0})
    (problem,) = err.value.problems
    assert problem.line == 7 and "k must be at least 0, got -1.0" in problem.message


def test_check_prints_what_the_closed_loop_rule_derived_and_its_warnings(repo):
    cli = [sys.executable, "-m", "ultrafine.tools.cli", "check"]
    graph = str(repo / "graphs/sim-closed-loop.yaml")
    out = subprocess.run(cli + [graph, "--set", "loop_hz=5"], capture_output=True,
                         text=True, timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "derived: window_ms=400.0 dither_um=0.7 dither_hz=2.5" in out.stdout
    out = subprocess.run(cli + [graph, "--set", "loop_hz=1000", "--set", "window_ms=2"],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "ultrafine: warning:" in out.stderr and "shorter than the 10 ms" in out.stderr
    assert "derived: dither_um=0.7 dither_hz=500.0" in out.stdout
