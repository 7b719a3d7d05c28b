"""Descriptions of block types for ``ultrafine blocks`` (text or JSON)."""

from __future__ import annotations

import inspect
from typing import Any

from .block import Block
from .registry import builtin_blocks


def describe(cls: type[Block]) -> dict[str, Any]:
    """Ports (with message types), parameters (type, default, unit, doc, range) and timers."""
    doc = inspect.getdoc(cls) or ""
    return {
        "doc": doc.splitlines()[0] if doc else "",
        "module": cls.__module__,
        "inputs": {
            n: {
                "type": p.type.TYPE_NAME,
                "doc": p.doc,
                "required": p.required,
                "handled": n in cls.HANDLERS,
            }
            for n, p in cls.INPUTS.items()
        },
        "outputs": {n: {"type": p.type.TYPE_NAME, "doc": p.doc} for n, p in cls.OUTPUTS.items()},
        "params": {n: p.describe() for n, p in cls.PARAMS.items()},
        "timers": {m: r for m, r in cls.TIMERS.items()},
    }


def catalog() -> dict[str, dict[str, Any]]:
    return {name: describe(cls) for name, cls in builtin_blocks().items()}


def as_text(entries: dict[str, dict[str, Any]]) -> str:
    lines: list[str] = []
    for name, d in entries.items():
        lines.append(f"{name}: {d['doc']}")
        for port, p in d["inputs"].items():
            optional = "" if p["required"] else ", optional"
            lines.append(f"  in   {port:<16} {p['type']}{optional}  {p['doc']}")
        for port, p in d["outputs"].items():
            lines.append(f"  out  {port:<16} {p['type']}  {p['doc']}")
        for param, p in d["params"].items():
            default = "required" if p["required"] else f"= {p['default']!r}"
            unit = f" [{p['unit']}]" if p["unit"] else ""
            bounds = "".join(f" {k} {p[k]}" for k in ("min", "max", "gt", "lt") if k in p)
            choices = f" one of {p['choices']}" if "choices" in p else ""
            lines.append(
                f"  par  {param:<16} {p['type']} {default}{unit}{bounds}{choices}  {p['doc']}"
            )
        lines.append("")
    return "\n".join(lines)
