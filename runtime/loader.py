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
"""

from __future__ import annotations

import dataclasses
import difflib
import re
from pathlib import Path
from typing import Any

from . import registry
from .graph import DEFAULT_PROCESS, BlockSpec, EdgeSpec, Graph, ProcessSpec
from .graphcheck import algebraic_loops
from .params import ParamError
from .yamlsrc import LineDict, LineList, YamlError, load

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
    "description",
)
BLOCK_KEYS = ("name", "type", "params", "process", "doc")
EDGE_KEYS = ("from", "to", "policy", "capacity", "max_age_ms", "delay_ms", "hold")
VAR_KEYS = ("default", "doc", "choices", "min", "max", "unit")
_REF = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")


@dataclasses.dataclass
class Problem:
    """One validation error, located in the graph file."""

    path: str
    line: int
    message: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.message}"


class GraphError(Exception):
    """All the problems found in a graph; ``str()`` lists them one per line."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = sorted(problems, key=lambda p: p.line)
        super().__init__("\n".join(map(str, self.problems)))


def _suggest(name: str, options: Any) -> str:
    close = difflib.get_close_matches(str(name), [str(o) for o in options], n=1, cutoff=0.5)
    return f" (did you mean {close[0]!r}?)" if close else ""


class _Loader:
    def __init__(self, path: Path, text: str) -> None:
        self.path, self.text = path, text
        self.problems: list[Problem] = []
        self.broken: set[str] = set()  # blocks whose type could not be resolved
        self.wired_inputs: set[tuple[str, str]] = set()

    def error(self, line: int, message: str) -> None:
        self.problems.append(Problem(str(self.path), line, message))

    def check_keys(self, node: LineDict, allowed: tuple, what: str) -> None:
        for key in node:
            if key not in allowed:
                self.error(node.line(key), f"unknown key {key!r} in {what}{_suggest(key, allowed)}")

    # ---- vars -------------------------------------------------------------------------
    def load_vars(self, node: Any, overrides: dict[str, Any]) -> dict[str, Any]:
        values: dict[str, Any] = {}
        if node is None:
            node = LineDict()
        if not isinstance(node, dict):
            self.error(getattr(node, "start_line", 1), "vars must be a mapping of name: default")
            return values
        for name, spec in node.items():
            if isinstance(spec, dict):
                self.check_keys(spec, VAR_KEYS, f"var {name!r}")
                default = spec.get("default")
            else:
                spec, default = {}, spec
            value = default
            if name in overrides:
                value = self.coerce_var(name, default, overrides[name], node.line(name))
            if value is not None and "choices" in spec and value not in spec["choices"]:
                self.error(
                    node.line(name),
                    f"var {name!r} = {value!r} is not one of "
                    f"{', '.join(map(str, spec['choices']))}{_suggest(value, spec['choices'])}",
                )
            for bound, bad in (("min", lambda v, b: v < b), ("max", lambda v, b: v > b)):
                if bound in spec and isinstance(value, (int, float)) and bad(value, spec[bound]):
                    self.error(
                        node.line(name),
                        f"var {name!r} = {value} is out of range ({bound} {spec[bound]})",
                    )
            values[name] = value
        for name in overrides:
            if name not in values:
                self.error(
                    getattr(node, "start_line", 1) or 1,
                    f"--set {name}: the graph has no var {name!r}{_suggest(name, values)}",
                )
        return values

    def coerce_var(self, name: str, default: Any, value: Any, line: int) -> Any:
        if default is None or isinstance(value, type(default)):
            return value
        if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        self.error(
            line,
            f"--set {name}={value!r}: var {name!r} is a {type(default).__name__} "
            f"(default {default!r}), got {type(value).__name__}",
        )
        return default

    def substitute(self, value: Any, values: dict[str, Any], line: int) -> Any:
        """Replace ${name} references; a whole-string reference keeps the var's type."""
        if isinstance(value, str):
            whole = _REF.fullmatch(value)
            if whole:
                return self.lookup(whole.group(1), values, line)
            return _REF.sub(lambda m: str(self.lookup(m.group(1), values, line)), value)
        if isinstance(value, dict):
            return {
                k: self.substitute(v, values, getattr(value, "line", lambda _: line)(k))
                for k, v in value.items()
            }
        if isinstance(value, list):
            return [self.substitute(v, values, line) for v in value]
        return value

    def lookup(self, name: str, values: dict[str, Any], line: int) -> Any:
        if name not in values:
            self.error(line, f"unknown var ${{{name}}}{_suggest(name, values)}")
            return None
        return values[name]

    # ---- blocks -----------------------------------------------------------------------
    def load_blocks(
        self, node: Any, values: dict[str, Any], param_overrides: dict[str, dict[str, Any]]
    ) -> dict[str, BlockSpec]:
        blocks: dict[str, BlockSpec] = {}
        first_line: dict[str, int] = {}
        if not isinstance(node, list):
            self.error(getattr(node, "start_line", 1), "blocks must be a list")
            return blocks
        for i, item in enumerate(node):
            line = node.line(i)
            if not isinstance(item, dict):
                self.error(line, "each block must be a mapping with name and type")
                continue
            self.check_keys(item, BLOCK_KEYS, "a block")
            name, type_ = item.get("name"), item.get("type")
            if not isinstance(name, str) or not name.isidentifier():
                self.error(line, f"block name must be an identifier, got {name!r}")
                continue
            if name in first_line:
                self.error(
                    item.line("name"),
                    f"duplicate block name {name!r} (first defined at line {first_line[name]})",
                )
                continue
            first_line[name] = line
            if not isinstance(type_, str):
                self.error(line, f"block {name!r} needs a type")
                continue
            try:
                cls = registry.resolve(type_)
            except registry.UnknownBlockType as exc:
                self.error(item.line("type"), f"block {name!r}: {exc}")
                self.broken.add(name)  # its connections are not errors of their own
                continue
            raw = item.get("params") or LineDict()
            if not isinstance(raw, dict):
                self.error(item.line("params"), f"block {name!r}: params must be a mapping")
                raw = LineDict()
            params_line = item.line("params")
            params = self.substitute(dict(raw), values, params_line)
            params.update(param_overrides.pop(name, {}))
            resolved = self.check_params(name, cls, params, raw, params_line)
            process = item.get("process", DEFAULT_PROCESS)
            if not isinstance(process, str) or not process.isidentifier():
                self.error(item.line("process"), f"block {name!r}: process must be an identifier")
                process = DEFAULT_PROCESS
            blocks[name] = BlockSpec(name, type_, cls, resolved, process, line)
        for name, extra in param_overrides.items():
            for param in extra:
                self.error(
                    1,
                    f"--set {name}.{param}: the graph has no block {name!r}"
                    f"{_suggest(name, blocks)}",
                )
        return blocks

    def check_params(self, block: str, cls: Any, params: dict, raw: Any, line: int) -> dict:
        values: dict[str, Any] = {}
        for key, value in params.items():
            where = raw.line(key) if isinstance(raw, LineDict) and key in raw else line
            spec = cls.PARAMS.get(key)
            if spec is None:
                self.error(
                    where,
                    f"block {block!r} ({cls.__name__}) has no parameter {key!r}"
                    f"{_suggest(key, cls.PARAMS)}",
                )
                continue
            try:
                values[key] = spec.coerce(value)
            except ParamError as exc:
                self.error(where, f"block {block!r}: parameter {key!r}: {exc}")
        for key, spec in cls.PARAMS.items():
            if key not in values and key not in params:
                if spec.required:
                    self.error(line, f"block {block!r}: required parameter {key!r} is missing")
                else:
                    values[key] = spec.default
        if len(values) == len(cls.PARAMS):
            try:
                cls.check_params(values)
            except ParamError as exc:
                self.error(line, f"block {block!r}: {exc}")
        return values

    # ---- connections ------------------------------------------------------------------
    def load_edges(self, node: Any, blocks: dict[str, BlockSpec]) -> list[EdgeSpec]:
        edges: list[EdgeSpec] = []
        if node is None:
            return edges
        if not isinstance(node, list):
            self.error(getattr(node, "start_line", 1), "connections must be a list")
            return edges
        for i, item in enumerate(node):
            line = node.line(i)
            if not isinstance(item, dict) or "from" not in item or "to" not in item:
                self.error(line, "each connection needs from: block.port and to: block.port")
                continue
            self.check_keys(item, EDGE_KEYS, "a connection")
            src = self.port(item["from"], blocks, "OUTPUTS", item.line("from"))
            targets = item["to"] if isinstance(item["to"], list) else [item["to"]]
            policy = self.policy(item)
            for target in targets:
                dst = self.port(target, blocks, "INPUTS", item.line("to"))
                if dst is not None:
                    self.wired_inputs.add(dst)  # even if the edge is bad: no second error
                if src is None or dst is None or policy is None:
                    continue
                out_t = blocks[src[0]].cls.OUTPUTS[src[1]].type
                in_t = blocks[dst[0]].cls.INPUTS[dst[1]].type
                if not issubclass(out_t, in_t):
                    self.error(
                        line,
                        f"type mismatch: {src[0]}.{src[1]} carries {out_t.__name__} "
                        f"but {dst[0]}.{dst[1]} expects {in_t.__name__}",
                    )
                    continue
                edges.append(EdgeSpec(src[0], src[1], dst[0], dst[1], line=line, **policy))
        return edges

    def port(self, ref: Any, blocks: dict[str, BlockSpec], kind: str, line: int):
        if not isinstance(ref, str) or ref.count(".") != 1:
            self.error(line, f"expected block.port, got {ref!r}")
            return None
        block, port = ref.split(".")
        if block in self.broken:
            return None
        if block not in blocks:
            self.error(line, f"unknown block {block!r} in {ref!r}{_suggest(block, blocks)}")
            return None
        ports = getattr(blocks[block].cls, kind)
        if port not in ports:
            what = "output" if kind == "OUTPUTS" else "input"
            self.error(
                line,
                f"block {block!r} ({blocks[block].type}) has no {what} {port!r}"
                f"{_suggest(port, ports)}; its {what}s: {', '.join(ports) or 'none'}",
            )
            return None
        return block, port

    def policy(self, item: LineDict) -> dict[str, Any] | None:
        out: dict[str, Any] = {}
        ok = True
        policy = item.get("policy", "queue")
        if policy not in ("queue", "latest"):
            self.error(item.line("policy"), f"policy must be queue or latest, got {policy!r}")
            ok = False
        out["policy"] = policy
        for key, kind in (
            ("capacity", int),
            ("max_age_ms", float),
            ("delay_ms", float),
            ("hold", bool),
        ):
            if key not in item:
                continue
            value = item[key]
            good = (
                isinstance(value, bool)
                if kind is bool
                else (
                    isinstance(value, (int, float))
                    and not isinstance(value, bool)
                    and (kind is float or isinstance(value, int))
                )
            )
            if not good or (kind is not bool and value < 0) or (key == "capacity" and value < 1):
                self.error(
                    item.line(key),
                    f"{key} must be a {'positive ' if kind is not bool else ''}"
                    f"{kind.__name__}, got {value!r}",
                )
                ok = False
                continue
            out[key] = kind(value)
        if "max_age_ms" in out and policy != "latest":
            self.error(item.line("max_age_ms"), "max_age_ms applies to policy: latest only")
            ok = False
        if "capacity" in out and policy != "queue":
            self.error(item.line("capacity"), "capacity applies to policy: queue only")
            ok = False
        return out if ok else None


def load_graph(
    path: str | Path,
    overrides: dict[str, Any] | None = None,
    seed: int | None = None,
    duration_s: float | None = None,
    text: str | None = None,
    extra_expose: list[str] | None = None,
) -> Graph:
    """Load and validate a graph file; raise GraphError listing every problem.

    ``overrides`` maps var names, or ``block.param``, to values (from ``--set``);
    ``extra_expose`` adds output ports (``block.port`` or ``all``) to publish on zenoh.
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
    ld = _Loader(path, text)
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
    values = ld.load_vars(doc.get("vars"), var_overrides)
    top = {
        k: ld.substitute(doc.get(k), values, doc.line(k))
        for k in ("clock", "seed", "duration_s", "name", "namespace")
    }
    blocks = ld.load_blocks(doc.get("blocks", LineList()), values, param_overrides)
    edges = ld.load_edges(doc.get("connections"), blocks)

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
        line = min(blocks[b].line for b in cycle)
        ld.error(
            line,
            "algebraic loop through blocks "
            + " -> ".join(cycle + [cycle[0]])
            + ": give one connection of the cycle delay_ms > 0 or hold: true",
        )
    processes = _load_processes(ld, doc, blocks)
    expose = _load_expose(ld, doc, blocks, extra_expose or [])
    if clock == "virtual" and len(processes) > 1:
        ld.error(
            doc.line("clock"),
            f"clock: virtual runs in one process, but blocks are placed in "
            f"{', '.join(sorted(processes))}: use clock: realtime for several processes",
        )
    timed = [b.name for b in blocks.values() if b.cls.TIMERS]
    if clock == "virtual" and duration is None and timed:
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
    )


def _check_inputs(ld: _Loader, blocks: dict[str, BlockSpec], edges: list[EdgeSpec]) -> None:
    wired = {(e.dst, e.dst_port) for e in edges} | ld.wired_inputs
    for block in blocks.values():
        for port, spec in block.cls.INPUTS.items():
            if spec.required and (block.name, port) not in wired:
                ld.error(
                    block.line,
                    f"required input {block.name}.{port} ({spec.type.__name__}) is not connected",
                )


def _load_processes(ld: _Loader, doc: LineDict, blocks: dict[str, BlockSpec]) -> dict:
    used = sorted({b.process for b in blocks.values()}) or [DEFAULT_PROCESS]
    node = doc.get("processes") or {}
    processes = {name: ProcessSpec(name) for name in used}
    if not isinstance(node, dict):
        ld.error(doc.line("processes"), "processes must be a mapping of name: settings")
        return processes
    for name, spec in node.items():
        if name not in processes:
            ld.error(node.line(name), f"process {name!r} has no blocks{_suggest(name, used)}")
            continue
        if not isinstance(spec, dict):
            ld.error(node.line(name), f"process {name!r}: expected listen/connect lists")
            continue
        ld.check_keys(spec, ("listen", "connect"), f"process {name!r}")
        for key in ("listen", "connect"):
            value = spec.get(key, [])
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                ld.error(spec.line(key), f"process {name!r}: {key} must be a list of endpoints")
            else:
                setattr(processes[name], key, list(value))
    return processes


def _load_expose(
    ld: _Loader, doc: LineDict, blocks: dict[str, BlockSpec], extra: list[str]
) -> list[tuple[str, str]]:
    """Output ports published on zenoh for outside subscribers (``all`` for every one)."""
    node = doc.get("expose") or []
    refs = (node if isinstance(node, list) else [node]) + list(extra)
    line = doc.line("expose") if "expose" in doc else 1
    out: list[tuple[str, str]] = []
    for ref in refs:
        if ref == "all":
            out += [(b.name, p) for b in blocks.values() for p in b.cls.OUTPUTS]
            continue
        found = ld.port(ref, blocks, "OUTPUTS", line)
        if found is not None:
            out.append(found)
    return list(dict.fromkeys(out))
