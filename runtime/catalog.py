"""Descriptions of block types for ``ultrafine blocks`` (text or JSON)."""

from __future__ import annotations

import inspect
import re
from typing import Any

from ultrafine.runtime.block import Block
from ultrafine.runtime.registry import builtin_blocks

# Words whose final '.' does not end a sentence ("e.g. a star", "cf. section 4").
_ABBREVIATIONS = {"e.g", "i.e", "cf", "vs", "approx", "fig", "eq", "al", "resp"}
_SENTENCE_END = re.compile(r"[.!?](?=\s|$)")


def summary(doc: str) -> str:
    """The first sentence of a docstring, on one line, without reStructuredText backticks.

    A sentence ends at '.', '!' or '?' followed by white space or the end (so '0.5' and
    'NOTES.md' do not end one), except after an abbreviation such as 'e.g.'. A first
    paragraph with no sentence end is given whole.
    """
    paragraph = " ".join(re.split(r"\n\s*\n", inspect.cleandoc(doc))[0].split())
    paragraph = re.sub(r"``(.+?)``", r"\1", paragraph)
    paragraph = re.sub(r"`([^`]+)`", r"\1", paragraph).replace("`", "")
    for end in _SENTENCE_END.finditer(paragraph):
        words = paragraph[: end.start()].split()
        if end.group() == "." and words and words[-1].lstrip("(").lower() in _ABBREVIATIONS:
            continue
        return paragraph[: end.end()]
    return paragraph


def describe(cls: type[Block]) -> dict[str, Any]:
    """Ports (with message types), parameters (type, default, unit, doc, range) and timers."""
    return {
        "doc": summary(inspect.getdoc(cls) or ""),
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
