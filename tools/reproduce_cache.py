"""The result cache of ``ultrafine reproduce``: a run is keyed by what decides its outcome.

The key of a graph run is the sha256 of its resolved graph (vars substituted, overrides and
seed applied, as :func:`~ultrafine.runtime.loading.loader.load_graph` gives it), of the code
version (every source file of the blocks, runtime, drivers and graphs, and the task runner),
and of what the run keeps (rows file and columns). Editing a block, a graph or a var
therefore recomputes exactly the runs it touches; editing the report or the figures
recomputes nothing. The compute benchmark's key adds the machine (its timings are the
machine's). Entries are JSON files, written atomically; an unreadable one is recomputed.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
from pathlib import Path
from typing import Any

from ultrafine.runtime.files import write_text_atomic
from ultrafine.tools.repo_info import REPO

# the sources whose change can change a run's result
CODE_DIRS = ("blocks", "runtime", "drivers", "graphs")
CODE_FILES = ("tools/reproduce_task.py", "tools/run_pool.py", "tools/bench_pipeline.py")


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/ultrafine/reproduce`` (``~/.cache/...`` by default)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ultrafine" / "reproduce"


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """The sha256 of every ``.py``/``.yaml``/``.json5`` source file that can change a result."""
    digest = hashlib.sha256()
    files = [REPO / f for f in CODE_FILES]
    for d in CODE_DIRS:
        files += [p for p in (REPO / d).rglob("*") if p.suffix in (".py", ".yaml", ".json5")]
    for path in sorted(f for f in files if f.is_file() and "__pycache__" not in f.parts):
        digest.update(str(path.relative_to(REPO)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def resolved_graph(task: dict[str, Any]) -> str:
    """The task's graph as loaded (canonical JSON, without the file's own path)."""
    from ultrafine.runtime.loading.loader import load_graph

    graph = load_graph(Path(task["graph"]), dict(task["sets"]), seed=task["seed"])
    doc = dataclasses.asdict(graph)
    doc.pop("path", None)
    return json.dumps(doc, sort_keys=True, default=str)


def task_key(task: dict[str, Any], machine: str) -> str:
    """The cache key of one task (raises the loader's GraphError for a bad graph)."""
    what = {
        "kind": task["kind"],
        "rows_file": task["rows_file"],
        "columns": task["columns"],
        "code": code_version(),
    }
    if task["kind"] == "graph":
        what["graph"] = resolved_graph(task)
    else:
        what.update(sets=task["sets"], seed=task["seed"], machine=machine)
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()


@dataclasses.dataclass
class Cache:
    """Results by key under ``root`` (None: no caching)."""

    root: Path | None

    def _path(self, key: str) -> Path:
        assert self.root is not None
        return self.root / key[:2] / f"{key}.json"

    def get(self, key: str) -> dict[str, Any] | None:
        """The stored ok result, or None (missing, unreadable or failed: run again)."""
        if self.root is None:
            return None
        try:
            result = json.loads(self._path(key).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        return result if isinstance(result, dict) and result.get("status") == "ok" else None

    def put(self, key: str, result: dict[str, Any]) -> None:
        """Store an ok result (failed runs are not cached: a rerun tries them again)."""
        if self.root is None or result.get("status") != "ok":
            return
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, json.dumps(result))
