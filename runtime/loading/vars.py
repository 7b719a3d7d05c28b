"""Graph vars: defaults, ``--set`` overrides with their types and ranges, ``${name}``."""

from __future__ import annotations

import re
from typing import Any

from ultrafine.runtime.loading.context import LoadContext
from ultrafine.runtime.loading.derive import AUTO
from ultrafine.runtime.loading.problems import suggest
from ultrafine.runtime.loading.yamlsrc import LineDict
from ultrafine.runtime.params import given

VAR_KEYS = ("default", "doc", "choices", "min", "max", "unit", "required")
_REF = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")


# vars -------------------------------------------------------------------------
def load_vars(ld: LoadContext, node: Any, overrides: dict[str, Any]) -> dict[str, Any]:
    values: dict[str, Any] = {}
    if node is None:
        node = LineDict()
    if not isinstance(node, dict):
        ld.error(getattr(node, "start_line", 1), "vars must be a mapping of name: default")
        return values
    for name, spec in node.items():
        before = len(ld.problems)
        if isinstance(spec, dict):
            ld.check_keys(spec, VAR_KEYS, f"var {name!r}")
            default = spec.get("default")
        else:
            spec, default = {}, spec
        _check_spec(ld, name, spec, node.line(name))
        value = default
        if name in overrides:
            value = coerce_var(ld, name, default, overrides[name], node.line(name))
        if value is not None and "choices" in spec and value not in spec["choices"]:
            ld.error(
                node.line(name),
                f"var {name!r} = {value!r} is not one of "
                f"{', '.join(map(str, spec['choices']))}{suggest(value, spec['choices'])}",
            )
        for bound, bad in (("min", lambda v, b: v < b), ("max", lambda v, b: v > b)):
            if bound in spec and isinstance(value, (int, float)) and bad(value, spec[bound]):
                ld.error(
                    node.line(name),
                    f"var {name!r} = {value} is out of range ({bound} {spec[bound]})",
                )
        ld.var_lines[name], ld.var_docs[name] = node.line(name), str(spec.get("doc", ""))
        if spec.get("required") is True and not given(value):
            need_var(ld, name)
        if len(ld.problems) > before:  # reported here: not again for the params it feeds
            ld.bad_vars.add(name)
        values[name] = value
    for name in overrides:
        if name not in values:
            ld.error(
                getattr(node, "start_line", 1) or 1,
                f"{ld.given_by} {name}: the graph has no var {name!r}{suggest(name, values)}",
            )
    return values


def need_var(ld: LoadContext, name: str, feeds: str = "") -> None:
    """Report a var that must be given and is not (once per var), with how to give it."""
    if name in ld.bad_vars:
        return
    doc = ld.var_docs.get(name, "")
    ld.error(
        ld.var_lines.get(name, 1),
        f"var {name!r} must be given{feeds}: set it with --set {name}=VALUE"
        + (f" -- {doc}" if doc else ""),
    )
    ld.bad_vars.add(name)


def var_of(raw: Any) -> str | None:
    """The var a parameter's raw value is, when it is exactly ``"${name}"``."""
    whole = _REF.fullmatch(raw) if isinstance(raw, str) else None
    return whole.group(1) if whole else None


def _check_spec(ld: LoadContext, name: str, spec: dict, line: int) -> None:
    """Bounds are numbers and choices a list; a bad one is reported and dropped (found
    by tests/runtime/loading/test_loader_fuzz.py: a string bound crashed the comparison)."""
    for bound in ("min", "max"):
        b = spec.get(bound)
        if bound in spec and (not isinstance(b, (int, float)) or isinstance(b, bool)):
            ld.error(line, f"var {name!r}: {bound} must be a number, got {b!r}")
            spec.pop(bound)
    if "choices" in spec and not isinstance(spec["choices"], list):
        ld.error(line, f"var {name!r}: choices must be a list, got {spec['choices']!r}")
        spec.pop("choices")


def coerce_var(ld: LoadContext, name: str, default: Any, value: Any, line: int) -> Any:
    if default is None or default == AUTO or isinstance(value, type(default)):
        return value  # an auto var takes the type its rule derives (graph_derive.py)
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    ld.error(
        line,
        f"{ld.given_by} {name}={value!r}: var {name!r} is a {type(default).__name__} "
        f"(default {default!r}), got {type(value).__name__}",
    )
    return default


def substitute(ld: LoadContext, value: Any, values: dict[str, Any], line: int) -> Any:
    """Replace ${name} references; a whole-string reference keeps the var's type."""
    if isinstance(value, str):
        whole = _REF.fullmatch(value)
        if whole:
            return lookup(ld, whole.group(1), values, line)
        return _REF.sub(lambda m: str(lookup(ld, m.group(1), values, line)), value)
    if isinstance(value, dict):
        return {
            k: substitute(ld, v, values, getattr(value, "line", lambda _: line)(k))
            for k, v in value.items()
        }
    if isinstance(value, list):
        return [substitute(ld, v, values, line) for v in value]
    return value


def lookup(ld: LoadContext, name: str, values: dict[str, Any], line: int) -> Any:
    if name not in values:
        ld.error(line, f"unknown var ${{{name}}}{suggest(name, values)}")
        return None
    return values[name]
