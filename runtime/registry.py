"""Where block types come from: the ``ultrafine.blocks`` package, installed plugins
(entry point group ``ultrafine.blocks``), and ``package.module:ClassName`` paths in a graph.

A block's type name is its class name (``Gain``), unless the class sets ``TYPE``. A module
of ``ultrafine.blocks`` that needs an optional package that is not installed (numba for
the compiled EVT 3.0 decoder, say) is skipped, and an unknown type names what was skipped.
"""

from __future__ import annotations

import difflib
import importlib
import pkgutil
from functools import lru_cache
from importlib import metadata

from .block import Block


class UnknownBlockType(LookupError):
    """A type name that no registered block has; ``suggestion`` is the closest one."""

    def __init__(self, name: str, suggestion: str | None, detail: str = "") -> None:
        hint = f" (did you mean {suggestion!r}?)" if suggestion else ""
        super().__init__(f"unknown block type {name!r}{hint}{detail}")
        self.suggestion = suggestion


def type_name(cls: type[Block]) -> str:
    return cls.__dict__.get("TYPE", cls.__name__)


#: modules of ultrafine.blocks skipped for a missing optional package: module -> reason
SKIPPED: dict[str, str] = {}


def _import_optional(name: str):
    """Import a module of ours; None (noted in SKIPPED) if a package outside it is missing."""
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name is None or exc.name.split(".")[0] == "ultrafine":
            raise  # our own module is missing: a real error
        SKIPPED[name] = f"needs {exc.name!r}, which is not installed"
        return None


@lru_cache(maxsize=1)
def builtin_blocks() -> dict[str, type[Block]]:
    """Every block class in ultrafine.blocks and in installed plugins, by type name."""
    found: dict[str, type[Block]] = {}
    package = importlib.import_module("ultrafine.blocks")
    modules = [package]
    for info in pkgutil.walk_packages(package.__path__, prefix="ultrafine.blocks."):
        module = _import_optional(info.name)
        if module is not None:
            modules.append(module)
    for ep in metadata.entry_points(group="ultrafine.blocks"):
        modules.append(ep.load())
    for module in modules:
        for obj in vars(module).values():
            if isinstance(obj, type) and issubclass(obj, Block) and obj is not Block:
                if obj.__module__ != getattr(module, "__name__", None):
                    continue  # count a class once, in the module that defines it
                name = type_name(obj)
                if name in found and found[name] is not obj:
                    raise TypeError(
                        f"block type {name!r} is defined by both {found[name].__module__} "
                        f"and {obj.__module__}"
                    )
                found[name] = obj
    return dict(sorted(found.items()))


def resolve(name: str) -> type[Block]:
    """The block class for a graph's ``type:`` (UnknownBlockType if none)."""
    if ":" in name:
        module_name, _, attr = name.partition(":")
        try:
            obj = getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError) as exc:
            raise UnknownBlockType(name, None, f": {exc}") from None
        if not (isinstance(obj, type) and issubclass(obj, Block)):
            raise UnknownBlockType(name, None, ": not a Block subclass")
        return obj
    blocks = builtin_blocks()
    if name in blocks:
        return blocks[name]
    close = difflib.get_close_matches(name, blocks, n=1, cutoff=0.5)
    if not close:
        lowered = {k.lower(): k for k in blocks}
        close = [lowered[name.lower()]] if name.lower() in lowered else []
    skipped = "".join(f"; {m} was skipped: it {why}" for m, why in sorted(SKIPPED.items()))
    raise UnknownBlockType(name, close[0] if close else None, skipped)
