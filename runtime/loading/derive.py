"""Vars derived by a rule: a graph's ``derive: package.module:function`` fills in the vars
left at ``auto`` from the others (a loop's window and dither from its rate and stage, say),
and may warn about values it can tell will not work. A var given with ``--set`` is the
user's, never overwritten; the rule sees it, so what it derives follows from it.

The rule is a plain function of the vars (a dict, ``auto`` where not yet given) returning
a :class:`Derived`; a ``ValueError`` it raises is a graph error on the ``derive:`` line.
The framework knows nothing of what the vars mean.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any

from ultrafine.runtime.loading.context import LoadContext

AUTO = "auto"


@dataclasses.dataclass(frozen=True)
class Derived:
    """What a derive rule gives: a value for each var it can derive, and warnings (each
    names the limit a value is beyond)."""

    values: dict[str, Any]
    warnings: list[str] = dataclasses.field(default_factory=list)


def derive_vars(ld: LoadContext, doc, values: dict[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """Fill the ``auto`` vars of ``values`` in place from the graph's rule; returns the
    values it set and the rule's warnings (``path:line: message``)."""
    autos = [n for n, v in values.items() if v == AUTO and n not in ld.bad_vars]
    if "derive" not in doc:
        for name in autos:
            ld.error(ld.var_lines.get(name, 1), f"var {name!r} is {AUTO!r}, but the graph "
                     "has no derive: rule to fill it in")  # fmt: skip
        ld.bad_vars.update(autos)  # reported here, not again by each parameter they feed
        return {}, []
    line = doc.line("derive")
    rule = _rule(ld, doc["derive"], line)
    out = None
    if rule is not None:
        try:
            out = rule(dict(values))
        except ValueError as exc:
            ld.error(line, f"derive: {doc['derive']}: {exc}")
    if rule is not None and out is not None and not isinstance(out, Derived):
        ld.error(line, f"derive: {doc['derive']} returned {type(out).__name__}, not Derived")
        out = None
    if out is None:  # reported once, here: not again by each parameter the vars feed
        ld.bad_vars.update(autos)
        return {}, []
    set_here = {}
    for name in autos:
        if name not in out.values:
            ld.error(ld.var_lines.get(name, 1), f"var {name!r} is {AUTO!r}, but "
                     f"{doc['derive']} gives no value for it")  # fmt: skip
            ld.bad_vars.add(name)
            continue
        values[name] = set_here[name] = out.values[name]
    return set_here, [f"{ld.path}:{line}: {w}" for w in out.warnings]


def _rule(ld: LoadContext, spec: Any, line: int):
    if not isinstance(spec, str) or ":" not in spec:
        ld.error(line, f"derive: must be package.module:function, got {spec!r}")
        return None
    module_name, _, attr = spec.partition(":")
    try:
        rule = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as exc:
        ld.error(line, f"derive: cannot load {spec}: {exc}")
        return None
    if not callable(rule):
        ld.error(line, f"derive: {spec} is not a function")
        return None
    return rule
