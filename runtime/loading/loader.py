"""Load a graph YAML file into a :class:`Graph`, reporting every problem at once.

Each problem is a :class:`Problem` printed as ``path/to/graph.yaml:LINE: message``.
The schema (see docs/graphs.md)::

    name: demo                 # optional, default: the file's stem
    clock: virtual             # virtual | realtime
    seed: 1
    duration_s: 10
    vars:                      # referenced as ${name}; overridable with --set name=value
      gain: 2.0                # shorthand: the default
      shape: {default: sine, choices: [sine, square], doc: "waveform"}
    blocks:
      - {name: src, type: SineSource, params: {freq_hz: "${gain}"}, process: main}
    connections:
      - {from: src.out, to: [gain.inp], policy: latest, max_age_ms: 5}
    processes:
      main: {listen: ["tcp/127.0.0.1:7447"], connect: []}
    hosts:                     # optional: machines (docs/deployment.md); then host: on blocks
      jetson: {mode: peer, listen: ["tcp/10.0.0.2:7447"], connect: ["tcp/10.0.0.1:7447"]}
    derive: package.module:function   # optional: fills vars left at auto (graph_derive.py)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ultrafine.runtime.graph import DEFAULT_PROCESS, BlockSpec, EdgeSpec, Graph, ProcessSpec
from ultrafine.runtime.loading.blocks import load_blocks
from ultrafine.runtime.loading.check import algebraic_loops
from ultrafine.runtime.loading.context import LoadContext
from ultrafine.runtime.loading.derive import derive_vars
from ultrafine.runtime.loading.edges import load_edges, resolve_outputs
from ultrafine.runtime.loading.hosts import load_hosts
from ultrafine.runtime.loading.problems import GraphError, Problem, suggest
from ultrafine.runtime.loading.record import load_record
from ultrafine.runtime.loading.vars import load_vars, substitute
from ultrafine.runtime.loading.yamlsrc import LineDict, LineList, YamlError, load

TOP_KEYS = (
    "name",
    "clock",
    "seed",
    "duration_s",
    "vars",
    "blocks",
    "connections",
    "processes",
    "namespace",
    "expose",
    "record",
    "description",
    "hosts",
    "derive",
)
def load_graph(
    path: str | Path,
    overrides: dict[str, Any] | None = None,
    seed: int | None = None,
    duration_s: float | None = None,
    text: str | None = None,
    extra_expose: list[str] | None = None,
    extra_record: list[str] | None = None,
) -> Graph:
    """Load and validate a graph file; raise GraphError listing every problem.

    ``overrides`` maps var names, or ``block.param``, to values (from ``--set``);
    ``extra_expose`` adds output ports (``block.port`` or ``all``) to publish on zenoh;
    ``extra_record`` adds output ports to the MCAP recording (docs/recording.md).
    """
    path = Path(path)
    overrides = dict(overrides or {})
    if text is None:
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise GraphError(
                [Problem(str(path), 0, f"cannot read graph: {exc.strerror}")]
            ) from None
    ld = LoadContext(path, text)
    try:
        doc, duplicates = load(text)
    except YamlError as exc:
        raise GraphError([Problem(str(path), exc.line, f"{exc} (column {exc.column})")]) from None
    for key, line in duplicates:
        ld.error(line, f"duplicate key {key!r}")
    if not isinstance(doc, dict):
        raise GraphError([Problem(str(path), 1, "a graph must be a YAML mapping")])
    ld.check_keys(doc, TOP_KEYS, "the graph")

    var_overrides = {k: v for k, v in overrides.items() if "." not in k}
    param_overrides: dict[str, dict[str, Any]] = {}
    for key, value in overrides.items():
        if "." in key:
            block, _, param = key.partition(".")
            param_overrides.setdefault(block, {})[param] = value
    values = load_vars(ld, doc.get("vars"), var_overrides)
    derived, warnings = derive_vars(ld, doc, values)
    top = {
        k: substitute(ld, doc.get(k), values, doc.line(k))
        for k in ("clock", "seed", "duration_s", "name", "namespace")
    }
    blocks = load_blocks(ld, doc.get("blocks", LineList()), values, param_overrides)
    edges = load_edges(ld, doc.get("connections"), blocks, values)
    edges += [e for part in ld.parts.values() for e in part.edges]  # inside the parts

    clock = top["clock"] or "virtual"
    if clock not in ("virtual", "realtime"):
        ld.error(doc.line("clock"), f"clock must be virtual or realtime, got {clock!r}")
    seed = seed if seed is not None else (top["seed"] if top["seed"] is not None else 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        ld.error(doc.line("seed"), f"seed must be a non-negative integer, got {seed!r}")
        seed = 0
    duration = duration_s if duration_s is not None else top["duration_s"]
    if duration is not None and (
        isinstance(duration, bool) or not isinstance(duration, (int, float)) or duration <= 0
    ):
        ld.error(doc.line("duration_s"), f"duration_s must be a positive number, got {duration!r}")
        duration = None

    _check_inputs(ld, blocks, edges)
    for cycle in algebraic_loops(blocks, edges):
        line = min(ld.line_of(blocks[b]) for b in cycle)
        ld.error(
            line,
            "algebraic loop through blocks "
            + " -> ".join(cycle + [cycle[0]])
            + ": give one connection of the cycle delay_ms > 0 or hold: true",
        )
    processes = _load_processes(ld, doc, blocks)
    hosts = load_hosts(ld, doc, blocks, values)
    expose = _load_expose(ld, doc, blocks, extra_expose or [])
    record = load_record(ld, doc, blocks, extra_record or [])
    if record is not None and len(processes) > 1:  # the supervisor records them over zenoh
        expose = list(dict.fromkeys(expose + record.ports))
    if clock == "virtual" and len(processes) > 1:
        ld.error(
            doc.line("clock"),
            f"clock: virtual runs in one process, but blocks are placed in "
            f"{', '.join(sorted(processes))}: use clock: realtime for several processes",
        )
    timed = [b.name for b in blocks.values() if b.cls.TIMERS]
    ends = any(b.cls.ENDS_RUN for b in blocks.values())  # a file source stops at its end
    if clock == "virtual" and duration is None and timed and not ends:
        ld.error(
            doc.line("duration_s") if "duration_s" in doc else 1,
            f"blocks {', '.join(timed)} run timers, so a virtual-time run would never end: "
            "give duration_s (or --duration)",
        )
    if ld.problems:
        raise GraphError(ld.problems)
    name = top["name"] or path.stem
    return Graph(
        name=str(name),
        path=path,
        clock=clock,
        seed=seed,
        duration_s=float(duration) if duration is not None else None,
        vars=values,
        blocks=blocks,
        edges=edges,
        processes=processes,
        namespace=str(top["namespace"] or name),
        overrides=overrides,
        expose=expose,
        record=record,
        hosts=hosts,
        derived=derived,
        warnings=warnings,
        parts=ld.parts,
    )


def _check_inputs(ld: LoadContext, blocks: dict[str, BlockSpec], edges: list[EdgeSpec]) -> None:
    wired = {(e.dst, e.dst_port) for e in edges} | ld.wired_inputs
    for block in blocks.values():
        for port, spec in block.cls.INPUTS.items():
            if spec.required and (block.name, port) not in wired:
                ld.error(
                    ld.line_of(block),
                    f"required input {block.name}.{port} ({spec.type.__name__}) is not connected"
                    + _part_port(ld, block.name, port),
                )


def _part_port(ld: LoadContext, block: str, port: str) -> str:
    """`` (the input 'p' of part 'x')`` when a part offers this inner input as its own."""
    for name, part in ld.parts.items():
        for offered, refs in part.inputs.items():
            if (block, port) in refs:
                return f" (part {name!r} offers it as its input {name}.{offered})"
    return ""


def _load_processes(ld: LoadContext, doc: LineDict, blocks: dict[str, BlockSpec]) -> dict:
    used = sorted({b.process for b in blocks.values()}) or [DEFAULT_PROCESS]
    node = doc.get("processes") or {}
    processes = {name: ProcessSpec(name) for name in used}
    if not isinstance(node, dict):
        ld.error(doc.line("processes"), "processes must be a mapping of name: settings")
        return processes
    for name, spec in node.items():
        if name not in processes:
            ld.error(node.line(name), f"process {name!r} has no blocks{suggest(name, used)}")
            continue
        if not isinstance(spec, dict):
            ld.error(node.line(name), f"process {name!r}: expected listen/connect lists")
            continue
        ld.check_keys(spec, PROCESS_KEYS, f"process {name!r}")
        for key in ("listen", "connect"):
            value = spec.get(key, [])
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                ld.error(spec.line(key), f"process {name!r}: {key} must be a list of endpoints")
            else:
                setattr(processes[name], key, list(value))
        _restart_policy(ld, spec, processes[name])
    return processes


PROCESS_KEYS = ("listen", "connect", "restarts", "restart_backoff_s", "hang_timeout_s")


def _restart_policy(ld: LoadContext, spec: LineDict, process: ProcessSpec) -> None:
    """``restarts`` (0 .. 100), ``restart_backoff_s`` (> 0, at most 60 s) and
    ``hang_timeout_s`` (> 0, at most 3600 s; absent: not watched)."""
    n, backoff = spec.get("restarts", 0), spec.get("restart_backoff_s", 0.5)
    if not isinstance(n, int) or isinstance(n, bool) or not 0 <= n <= 100:
        ld.error(spec.line("restarts"), f"process {process.name!r}: restarts must be 0 .. 100")
    else:
        process.restarts = n
    ok = isinstance(backoff, (int, float)) and not isinstance(backoff, bool)
    if not ok or not 0 < backoff <= 60:
        ld.error(
            spec.line("restart_backoff_s"),
            f"process {process.name!r}: restart_backoff_s must be a number of seconds in (0, 60]",
        )
    else:
        process.restart_backoff_s = float(backoff)
    hang = spec.get("hang_timeout_s")
    if hang is None:
        return
    if isinstance(hang, bool) or not isinstance(hang, (int, float)) or not 0 < hang <= 3600:
        ld.error(
            spec.line("hang_timeout_s"),
            f"process {process.name!r}: hang_timeout_s must be a number of seconds in (0, 3600]",
        )
    else:
        process.hang_timeout_s = float(hang)


def _load_expose(
    ld: LoadContext, doc: LineDict, blocks: dict[str, BlockSpec], extra: list[str]
) -> list[tuple[str, str]]:
    """Output ports published on zenoh for outside subscribers (``all`` for every one)."""
    node = doc.get("expose") or []
    refs = (node if isinstance(node, list) else [node]) + list(extra)
    line = doc.line("expose") if "expose" in doc else 1
    return resolve_outputs(ld, refs, blocks, line)
