"""The graph's ``blocks:``: each block's type resolved and its params checked, or a
subgraph's blocks brought in (an item with ``graph:``, graph_parts.py)."""

from __future__ import annotations

from typing import Any

from ultrafine.runtime import registry
from ultrafine.runtime.graph import DEFAULT_PROCESS, BlockSpec
from ultrafine.runtime.loading.context import LoadContext
from ultrafine.runtime.loading.parts import INCLUDE_KEYS, load_part
from ultrafine.runtime.loading.problems import suggest
from ultrafine.runtime.loading.vars import need_var, substitute, var_of
from ultrafine.runtime.loading.yamlsrc import LineDict
from ultrafine.runtime.params import ParamError, given

BLOCK_KEYS = ("name", "type", "params", "process", "doc", "host")


def load_blocks(
    ld: LoadContext,
    node: Any,
    values: dict[str, Any],
    param_overrides: dict[str, dict[str, Any]],
    report_unused: bool = True,
) -> dict[str, BlockSpec]:
    """The ``blocks:`` list: each block's class and checked params, or a part's blocks
    (an item with ``graph:``); ``--set block.param`` overrides are taken from
    ``param_overrides`` (those left over are errors, unless ``report_unused`` is false)."""
    blocks: dict[str, BlockSpec] = {}
    first_line: dict[str, int] = {}
    if not isinstance(node, list):
        ld.error(getattr(node, "start_line", 1), "blocks must be a list")
        return blocks
    for i, item in enumerate(node):
        line = node.line(i)
        if not isinstance(item, dict):
            ld.error(line, "each block must be a mapping with name and type")
            continue
        name, type_ = item.get("name"), item.get("type")
        if not isinstance(name, str) or not name.isidentifier():
            ld.error(line, f"block name must be an identifier, got {name!r}")
            continue
        if name in first_line:
            ld.error(
                item.line("name"),
                f"duplicate block name {name!r} (first defined at line {first_line[name]})",
            )
            continue
        first_line[name] = line
        if "graph" in item:  # a subgraph used as a block (graph_parts.py)
            ld.check_keys(item, INCLUDE_KEYS, "a part")
            inner = load_part(ld, item, name, line, values, param_overrides, load_blocks)
            for block, spec in inner.items():
                if block in first_line:
                    ld.error(line, f"part {name!r} brings block {block!r}, which is already "
                                   f"defined (line {first_line[block]})")  # fmt: skip
                    continue
                first_line[block] = line
                blocks[block] = spec
            continue
        ld.check_keys(item, BLOCK_KEYS, "a block")
        if not isinstance(type_, str):
            ld.error(line, f"block {name!r} needs a type")
            continue
        try:
            cls = registry.resolve(type_)
        except registry.UnknownBlockType as exc:
            ld.error(item.line("type"), f"block {name!r}: {exc}")
            ld.broken.add(name)  # its connections are not errors of their own
            continue
        raw = item.get("params") or LineDict()
        if not isinstance(raw, dict):
            ld.error(item.line("params"), f"block {name!r}: params must be a mapping")
            raw = LineDict()
        params_line = item.line("params")
        params = substitute(ld, dict(raw), values, params_line)
        overridden = param_overrides.pop(name, {})
        params.update(overridden)
        fed = {k: var_of(v) for k, v in raw.items() if k not in overridden and var_of(v)}
        resolved = check_params(ld, name, cls, params, raw, params_line, fed)
        host = item.get("host")
        if host is not None and (not isinstance(host, str) or not host.isidentifier()):
            ld.error(item.line("host"), f"block {name!r}: host must be an identifier")
            host = None
        if host is not None:
            ld.host_lines[name] = item.line("host")
        process = item.get("process", host or DEFAULT_PROCESS)  # a host's own process
        if not isinstance(process, str) or not process.isidentifier():
            ld.error(item.line("process"), f"block {name!r}: process must be an identifier")
            process = DEFAULT_PROCESS
        blocks[name] = BlockSpec(name, type_, cls, resolved, process, line, host)
    for name, extra in param_overrides.items() if report_unused else ():
        for param in extra:
            ld.error(
                1,
                f"--set {name}.{param}: the graph has no block {name!r}{suggest(name, blocks)}",
            )
    return blocks

def check_params(
    ld: LoadContext,
    block: str,
    cls: Any,
    params: dict,
    raw: Any,
    line: int,
    fed: dict | None = None,
) -> dict:
    """Coerce and check ``params``; ``fed`` maps params to the var they are exactly
    (an error in the var is reported once, at the var, not again here)."""
    values: dict[str, Any] = {}
    fed = fed or {}
    for key, value in params.items():
        where = raw.line(key) if isinstance(raw, LineDict) and key in raw else line
        spec = cls.PARAMS.get(key)
        if spec is None:
            ld.error(
                where,
                f"block {block!r} ({cls.__name__}) has no parameter {key!r}"
                f"{suggest(key, cls.PARAMS)}",
            )
            continue
        var = fed.get(key)
        if var is not None and spec.required and not given(value):
            need_var(ld, var, feeds=f" (block {block!r} needs it as {key!r})")
            continue
        try:
            values[key] = spec.coerce(value)
        except ParamError as exc:
            if var not in ld.bad_vars:
                ld.error(where, f"block {block!r}: parameter {key!r}: {exc}")
    for key, spec in cls.PARAMS.items():
        if key not in values and key not in params:
            if spec.required:
                ld.error(line, f"block {block!r}: required parameter {key!r} is missing")
            else:
                values[key] = spec.default
    if len(values) == len(cls.PARAMS) and not ld.bad_vars & set(fed.values()):
        try:
            cls.check_params(values)
        except ParamError as exc:
            ld.error(line, f"block {block!r}: {exc}")
    return values
