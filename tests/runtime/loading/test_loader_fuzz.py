"""Fuzz the graph loader (fault matrix rows 14-15): mutated graphs/*.yaml texts and random
YAML structures load or raise GraphError with a message; never another exception, never
a hang. Derandomized with a small budget in CI; tools/fuzz.py runs longer, seeded."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ultrafine.runtime.loading.loader import load_graph
from ultrafine.runtime.loading.problems import GraphError

GRAPHS = sorted((Path(__file__).resolve().parents[3] / "graphs").glob("*.yaml"))
TEXTS = [p.read_text() for p in GRAPHS]
FUZZ = settings(
    max_examples=int(os.environ.get("ULTRAFINE_FUZZ_EXAMPLES", "60")),
    derandomize="ULTRAFINE_FUZZ_EXAMPLES" not in os.environ,  # tools/fuzz.py: seeded
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
TOKENS = [
    ":",
    "-",
    "{",
    "}",
    "[",
    "]",
    ",",
    "\n",
    "  ",
    "#",
    '"',
    "'",
    "${",
    "}",
    "&a",
    "*a",
    "!!python/object:os.system",
    "null",
    "1e309",
    "-0",
    "nan",
    "0x1F",
    "~",
    "\t",
    "?",
]


def check(text: str) -> None:
    """``text`` loads, or its error is a GraphError with a message; quickly."""
    t0 = time.monotonic()
    try:
        load_graph(Path("fuzz.yaml"), text=text)
    except GraphError as exc:
        assert str(exc).strip(), "an empty error message"
    assert time.monotonic() - t0 < 5.0, "the loader took over 5 s"


@st.composite
def mutated(draw) -> str:
    text = draw(st.sampled_from(TEXTS))
    for _ in range(draw(st.integers(1, 4))):
        n = len(text)
        i = draw(st.integers(0, n))
        j = draw(st.integers(i, min(n, i + 40)))
        op = draw(st.sampled_from(["delete", "insert", "replace", "dup_line", "cut"]))
        if op == "delete":
            text = text[:i] + text[j:]
        elif op == "insert":
            text = text[:i] + draw(st.sampled_from(TOKENS) | st.text(max_size=8)) + text[i:]
        elif op == "replace":
            text = text[:i] + draw(st.sampled_from(TOKENS)) + text[j:]
        elif op == "dup_line":
            lines = text.splitlines(keepends=True) or [""]
            k = draw(st.integers(0, len(lines) - 1))
            text = "".join(lines[: k + 1] + lines[k:])
        else:
            text = text[:i]  # truncated
    return text


SCALARS = st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=12)
KEYS = st.sampled_from(
    [
        "name",
        "type",
        "params",
        "blocks",
        "connections",
        "from",
        "to",
        "vars",
        "clock",
        "duration_s",
        "seed",
        "policy",
        "hold",
        "record",
        "expose",
        "processes",
        "hosts",
        "default",
        "choices",
        "min",
        "max",
        "delay_ms",
        "max_age_ms",
        "capacity",
        "process",
    ]
) | st.text(max_size=8)
TREES = st.recursive(
    SCALARS,
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(KEYS, kids, max_size=5),
    max_leaves=25,
)
BLOCK_TYPES = st.sampled_from(["SineSource", "PointingPid", "SimulatedStage", "Nope", "Batcher"])


@st.composite
def graphs_ish(draw) -> dict:
    """Graph-shaped documents: real section names, block types and ports, random values."""
    blocks = [
        {
            "name": draw(st.sampled_from(["a", "b", "c", ""])),
            "type": draw(BLOCK_TYPES),
            "params": draw(st.dictionaries(KEYS, SCALARS, max_size=3)),
        }
        for _ in range(draw(st.integers(0, 3)))
    ]
    conns = [
        {
            "from": draw(st.sampled_from(["a.out", "b.command", "c.state", "a", "x.y.z"])),
            "to": draw(st.sampled_from(["b.estimate", "c.command", ["a.stage", "b.inp"], 3])),
            **draw(st.dictionaries(KEYS, SCALARS, max_size=2)),
        }
        for _ in range(draw(st.integers(0, 3)))
    ]
    doc = {"blocks": blocks, "connections": conns}
    doc.update(draw(st.dictionaries(KEYS, TREES, max_size=3)))
    return doc


@FUZZ
@given(mutated())
def test_mutated_graph_files(text):
    check(text)


@FUZZ
@given(TREES)
def test_random_yaml_structures(tree):
    check(yaml.safe_dump(tree, allow_unicode=True))


@FUZZ
@given(graphs_ish())
def test_graph_shaped_documents(doc):
    check(yaml.safe_dump(doc, allow_unicode=True))


def test_the_seeds_are_real_graphs():
    assert len(GRAPHS) >= 10


def test_found_by_fuzzing_bad_var_specs_are_clear_errors(tmp_path):
    """Two crashes the fuzzer found, kept as plain tests: a control character, and a
    var whose bound is not a number (or whose choices are not a list)."""
    for text, message in [
        ("\x1fname: x\n", "character #x001f is not allowed"),
        ("vars:\n  n: {default: 1.0, min: 'a doc'}\nblocks: []\n", "min must be a number"),
        ("vars:\n  n: {default: 1, max: [2]}\nblocks: []\n", "max must be a number"),
        ("vars:\n  n: {default: a, choices: 3}\nblocks: []\n", "choices must be a list"),
    ]:
        with pytest.raises(GraphError, match=message):
            load_graph(Path("fuzz.yaml"), text=text)
