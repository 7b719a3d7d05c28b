"""Subgraphs (parts): a graph file used as a block. Its vars are the include's params, its
inputs and outputs the include's ports; its blocks join the graph under their names (with a
prefix to use one part twice); problems inside it name its file and the include's line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ultrafine.runtime.execution.runner import run_graph
from ultrafine.runtime.loading.diagram import to_dot, to_mermaid
from ultrafine.runtime.loading.loader import load_graph
from ultrafine.runtime.loading.problems import GraphError

ROOT = Path(__file__).resolve().parents[3]

SCALE = """\
description: "gain then a second gain: k1 * k2"
vars:
  k1: {default: 2.0, doc: "first gain"}
  k2: 3.0
blocks:
  - {name: first, type: Gain, params: {k: "${k1}"}}
  - {name: second, type: Gain, params: {k: "${k2}"}}
connections:
  - {from: first.out, to: second.inp}
inputs:
  inp: first.inp
outputs:
  out: second.out
  half: first.out
"""

TWICE = """\
name: twice
clock: virtual
duration_s: 1.0
vars:
  k: 5.0
blocks:
  - {name: source, type: SineSource, params: {rate_hz: 50.0}}
  - {name: left, graph: parts/scale.yaml, prefix: left_, params: {k1: "${k}"}}
  - {name: right, graph: parts/scale.yaml, prefix: right_}
  - {name: stats_l, type: SignalStats, params: {prefix: l}}
  - {name: stats_r, type: SignalStats, params: {prefix: r}}
connections:
  - {from: source.out, to: [left.inp, right.inp]}
  - {from: left.out, to: stats_l.inp}
  - {from: right.out, to: stats_r.inp}
"""

WRITTEN_OUT = """\
name: written
clock: virtual
duration_s: 1.0
blocks:
  - {name: source, type: SineSource, params: {rate_hz: 50.0}}
  - {name: left_first, type: Gain, params: {k: 5.0}}
  - {name: left_second, type: Gain, params: {k: 3.0}}
  - {name: right_first, type: Gain, params: {k: 2.0}}
  - {name: right_second, type: Gain, params: {k: 3.0}}
  - {name: stats_l, type: SignalStats, params: {prefix: l}}
  - {name: stats_r, type: SignalStats, params: {prefix: r}}
connections:
  - {from: source.out, to: [left_first.inp, right_first.inp]}
  - {from: left_first.out, to: left_second.inp}
  - {from: right_first.out, to: right_second.inp}
  - {from: left_second.out, to: stats_l.inp}
  - {from: right_second.out, to: stats_r.inp}
"""


@pytest.fixture
def folder(tmp_path) -> Path:
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "scale.yaml").write_text(SCALE)
    (tmp_path / "twice.yaml").write_text(TWICE)
    (tmp_path / "written.yaml").write_text(WRITTEN_OUT)
    return tmp_path


def test_a_part_used_twice_runs_as_the_graph_written_out(folder):
    graph = load_graph(folder / "twice.yaml")
    assert {"left_first", "left_second", "right_first", "right_second"} <= set(graph.blocks)
    assert graph.blocks["left_first"].params["k"] == 5.0  # the include's param
    assert graph.blocks["right_first"].params["k"] == 2.0  # the part's default
    assert graph.parts["left"].inputs == {"inp": [("left_first", "inp")]}
    assert graph.parts["left"].outputs["out"] == ("left_second", "out")
    assert run_graph(graph, folder / "a", quiet=True).exit_code == 0
    assert run_graph(load_graph(folder / "written.yaml"), folder / "b", quiet=True).exit_code == 0
    got, want = (json.loads((folder / d / "metrics.json").read_text()) for d in "ab")
    assert got == want and got["l_count"] == 50
    assert got["l_mean"] == pytest.approx(15.0 / 6.0 * got["r_mean"])


def test_set_reaches_a_parts_params_and_its_blocks_params(folder):
    graph = load_graph(folder / "twice.yaml", {"left.k2": 7.0, "right_second.k": 11.0})
    assert graph.blocks["left_second"].params["k"] == 7.0
    assert graph.blocks["right_second"].params["k"] == 11.0
    with pytest.raises(GraphError, match=r"--set nowhere\.k: the graph has no block 'nowhere'"):
        load_graph(folder / "twice.yaml", {"nowhere.k": 1.0})


def test_problems_inside_a_part_name_its_file_and_the_include(folder):
    (folder / "parts" / "scale.yaml").write_text(SCALE.replace("type: Gain, params: {k: \"${k2}\"}",
                                                               "type: Gian"))  # fmt: skip
    with pytest.raises(GraphError) as caught:
        load_graph(folder / "twice.yaml")
    text = str(caught.value)
    part, including = folder / "parts" / "scale.yaml", folder / "twice.yaml"
    assert f"{part}:7: block 'second': unknown block type 'Gian'" in text
    assert f"(in part 'left', used at {including}:8)" in text
    assert f"(in part 'right', used at {including}:9)" in text
    assert "has no output" not in text  # the bad block's ports: no errors of their own


def test_a_part_param_or_port_it_does_not_have_is_named(folder):
    text = TWICE.replace('params: {k1: "${k}"}', "params: {k3: 1.0}").replace(
        "to: [left.inp, right.inp]", "to: [left.input, right.inp]")  # fmt: skip
    (folder / "bad.yaml").write_text(text)
    with pytest.raises(GraphError) as caught:
        load_graph(folder / "bad.yaml")
    text = str(caught.value)
    assert "part 'left' (parts/scale.yaml) has no param 'k3'" in text
    assert "its params: k1, k2" in text
    assert "part 'left' (scale.yaml) has no input 'input' (did you mean 'inp'?)" in text


def test_a_parts_input_left_unwired_is_named_as_the_parts(folder):
    (folder / "loose.yaml").write_text(TWICE.replace("to: [left.inp, right.inp]", "to: right.inp"))
    with pytest.raises(GraphError) as caught:
        load_graph(folder / "loose.yaml")
    assert "required input left_first.inp (Scalar) is not connected (part 'left' offers it " \
        "as its input left.inp)" in str(caught.value)


def test_a_missing_or_self_including_part_is_one_clear_error(folder):
    (folder / "gone.yaml").write_text(TWICE.replace("parts/scale.yaml, prefix: left_",
                                                    "parts/nope.yaml, prefix: left_"))  # fmt: skip
    with pytest.raises(GraphError, match=r"part 'left': cannot read 'parts/nope.yaml'"):
        load_graph(folder / "gone.yaml")
    loop = "vars: {}\nblocks:\n  - {name: again, graph: loop.yaml}\n"
    (folder / "parts" / "loop.yaml").write_text(loop)
    (folder / "loops.yaml").write_text("blocks:\n  - {name: outer, graph: parts/loop.yaml}\n")
    with pytest.raises(GraphError, match=r"part 'again' includes itself: loops.yaml -> "
                                         r"loop.yaml -> loop.yaml"):  # fmt: skip
        load_graph(folder / "loops.yaml")


def test_parts_may_use_parts(folder):
    (folder / "parts" / "deep.yaml").write_text(
        "vars: {k: 1.0}\nblocks:\n"
        '  - {name: inner, graph: scale.yaml, params: {k2: "${k}"}}\n'
        "inputs: {inp: inner.inp}\noutputs: {out: inner.out}\n"
    )
    left = 'parts/scale.yaml, prefix: left_, params: {k1: "${k}"}'
    (folder / "nested.yaml").write_text(TWICE.replace(left, "parts/deep.yaml, params: {k: 4.0}"))
    graph = load_graph(folder / "nested.yaml")
    assert graph.blocks["second"].params["k"] == 4.0
    assert ("first", "second") in {(e.src, e.dst) for e in graph.edges}
    assert ("source", "first") in {(e.src, e.dst) for e in graph.edges}


def test_the_diagram_draws_a_part_expanded_or_collapsed(folder):
    graph = load_graph(folder / "twice.yaml")
    expanded, collapsed = to_mermaid(graph), to_mermaid(graph, collapsed=True)
    assert 'subgraph part_left_main["part left (scale.yaml)"]' in expanded
    assert "left_first -->|" in expanded
    assert 'left["left<br/><i>part scale.yaml</i>"]' in collapsed
    assert 'source -->|"out -> inp"| left' in collapsed and "left_first" not in collapsed
    assert '"left" [label="left\\npart scale.yaml", shape=box3d]' in to_dot(graph, collapsed=True)


GRAPHS_WITH_THE_CHAIN = ["sim-closed-loop", "sim-closed-loop-can", "sim-closed-loop-monitor",
                         "sim-closed-loop-realistic", "soak-closed-loop", "sim-open-loop",
                         "desktop-jetson", "desktop-jetson-hil"]  # fmt: skip


@pytest.mark.parametrize("name", GRAPHS_WITH_THE_CHAIN)
def test_the_perception_chain_lives_once_in_graphs_parts(name):
    graph = load_graph(ROOT / "graphs" / f"{name}.yaml")
    assert graph.parts["perception"].path == ROOT / "graphs" / "parts" / "perception.yaml"
    chain = ["batcher", "hot_pixels", "median", "detector", "tracker"]
    assert [b for b in graph.blocks if b in chain] == chain
    text = (ROOT / "graphs" / f"{name}.yaml").read_text()
    assert "type: StarTracker" not in text and "type: Batcher" not in text


def test_ultrafine_graph_draws_parts_collapsed():
    done = subprocess.run([sys.executable, "-m", "ultrafine.tools.cli", "graph",
                           str(ROOT / "graphs" / "sim-closed-loop.yaml"), "--parts", "collapsed"],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert 'perception -->|"estimate -> measurement"| kalman' in done.stdout
