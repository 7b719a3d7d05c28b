"""Safe YAML loading that remembers the line of every mapping key and list item.

Mappings load as :class:`LineDict` and sequences as :class:`LineList`; ``.line(key)``
gives the 1-based line of a key (or item index), ``.start_line`` the line where the
node itself begins. Duplicate keys are reported rather than silently overwritten.
"""

from __future__ import annotations

import re
from typing import Any

import yaml


class LineDict(dict):
    """A dict that knows where its keys were written."""

    start_line = 0

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.lines: dict[Any, int] = {}

    def line(self, key: Any) -> int:
        return self.lines.get(key, self.start_line)


class LineList(list):
    """A list that knows where its items were written."""

    start_line = 0

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.lines: list[int] = []

    def line(self, index: int) -> int:
        return self.lines[index] if 0 <= index < len(self.lines) else self.start_line


class YamlError(ValueError):
    """Bad YAML: carries the 1-based line and column."""

    def __init__(self, message: str, line: int, column: int = 0) -> None:
        super().__init__(message)
        self.line, self.column = line, column


class _Loader(yaml.SafeLoader):
    duplicate_keys: list[tuple[str, int]]


def _mapping(loader: _Loader, node: yaml.MappingNode) -> LineDict:
    out = LineDict()
    out.start_line = node.start_mark.line + 1
    loader.flatten_mapping(node)
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        if key in out:
            loader.duplicate_keys.append((str(key), key_node.start_mark.line + 1))
        out[key] = loader.construct_object(value_node, deep=True)
        out.lines[key] = key_node.start_mark.line + 1
    return out


def _sequence(loader: _Loader, node: yaml.SequenceNode) -> LineList:
    out = LineList(loader.construct_object(child, deep=True) for child in node.value)
    out.start_line = node.start_mark.line + 1
    out.lines = [child.start_mark.line + 1 for child in node.value]
    return out


# YAML 1.1 (PyYAML) reads 1e-8 as a string; physical parameters are written that way.
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _sequence)


def load(text: str) -> tuple[Any, list[tuple[str, int]]]:
    """Parse YAML text safely; return (document, [(duplicate key, line), ...])."""
    try:
        loader = _Loader(text)  # its reader refuses control characters already
    except yaml.reader.ReaderError as exc:  # found by tests/runtime/loading/test_loader_fuzz.py
        line = text.count("\n", 0, max(exc.position, 0)) + 1
        raise YamlError(f"bad YAML: character #x{exc.character:04x} is not allowed", line) from None
    loader.duplicate_keys = []
    try:
        doc = loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else 1
        column = mark.column + 1 if mark else 0
        raise YamlError(f"bad YAML: {exc.problem or exc}", line, column) from None
    except yaml.YAMLError as exc:
        raise YamlError(f"bad YAML: {exc}", 1) from None
    finally:
        loader.dispose()
    return doc, loader.duplicate_keys


def parse_scalar(text: str) -> Any:
    """Parse a command-line value as YAML: 1e-8 -> float, true -> bool, abc -> str; a flow
    list or mapping written as one (``[47, 83]``, ``{kind: sine}``) is one; anything else
    that YAML would make a collection or nothing stays the text given."""
    try:
        value, _ = load(text)
    except YamlError:
        return text
    stripped = text.strip()
    flow = (stripped[:1], stripped[-1:]) in (("[", "]"), ("{", "}"))
    if isinstance(value, (dict, list)):
        return value if flow else text
    return text if value is None and text else value
