"""The state shared by the parts of the graph loader while one file is loaded.

Every ``graph_*`` module takes a :class:`LoadContext`: the file being read, the problems
found so far, and what later checks need to know (inputs already wired, vars already
reported). A subgraph (``graph_parts.py``) is loaded with a context of its own, whose
problems name its file and the line that included it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from ultrafine.runtime.loading.problems import Problem, suggest


@dataclasses.dataclass
class LoadContext:
    """One graph file being loaded (``included_at``: where a subgraph was used from)."""

    path: Path
    text: str = ""
    included_at: str = ""  # "in part 'p', used at graphs/a.yaml:12": said by every problem
    stack: tuple[Path, ...] = ()  # the files including this one, outermost first (cycles)
    problems: list[Problem] = dataclasses.field(default_factory=list)
    broken: set[str] = dataclasses.field(default_factory=set)  # blocks of an unknown type
    wired_inputs: set[tuple[str, str]] = dataclasses.field(default_factory=set)
    host_lines: dict[str, int] = dataclasses.field(default_factory=dict)  # block -> host: line
    var_lines: dict[str, int] = dataclasses.field(default_factory=dict)  # var -> its line
    var_docs: dict[str, str] = dataclasses.field(default_factory=dict)
    bad_vars: set[str] = dataclasses.field(default_factory=set)  # reported: not per param
    given_by: str = "--set"  # who sets the vars: the command line, or an include's params
    parts: dict[str, Any] = dataclasses.field(default_factory=dict)  # name -> PartSpec
    block_lines: dict[str, int] = dataclasses.field(default_factory=dict)  # part blocks: the
    # line of their include in this file (their own lines are in the part's file)

    def error(self, line: int, message: str) -> None:
        where = f" ({self.included_at})" if self.included_at else ""
        self.problems.append(Problem(str(self.path), line, message + where))

    def check_keys(self, node: Any, allowed: tuple, what: str) -> None:
        for key in node:
            if key not in allowed:
                self.error(node.line(key), f"unknown key {key!r} in {what}{suggest(key, allowed)}")

    def line_of(self, block: Any) -> int:
        """A block's line in this file: its own, or its include's for a part's block."""
        return self.block_lines.get(block.name, block.line)
