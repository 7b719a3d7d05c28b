"""Graph validation problems: where they are and what is wrong."""

from __future__ import annotations

import dataclasses
import difflib
from typing import Any


@dataclasses.dataclass
class Problem:
    """One validation error, located in the graph file (``line`` 0: the whole file)."""

    path: str
    line: int
    message: str

    def __str__(self) -> str:  # line 0: the file as a whole (it cannot be read, say)
        return (
            f"{self.path}:{self.line}: {self.message}"
            if self.line
            else f"{self.path}: {self.message}"
        )


class GraphError(Exception):
    """All the problems found in a graph; ``str()`` lists them one per line."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = sorted(problems, key=lambda p: p.line)
        super().__init__("\n".join(map(str, self.problems)))


def suggest(name: str, options: Any) -> str:
    close = difflib.get_close_matches(str(name), [str(o) for o in options], n=1, cutoff=0.5)
    return f" (did you mean {close[0]!r}?)" if close else ""
