"""Where block types come from: entry points of the group ``ultrafine.blocks`` (ultrafine's own
blocks, listed in its ``pyproject.toml``, and any installed plugin's), and
``package.module:ClassName`` paths in a graph.

An entry point is named by the block's type and points at its class
(``Gain = "ultrafine.blocks.signals.arithmetic:Gain"``), so a graph imports only the modules of
the types it uses: a graph without a CAN stage never loads ``canopen``. An entry point may also
point at a whole module (``myplugin = "myplugin.blocks"``); its blocks are loaded when a type is
not found by name. A block's type name is its class name (``Gain``) unless the class sets
``TYPE``. A block whose module needs a package that is not installed (numba, say) is an unknown
type whose error says what is missing; the graphs that do not use it still load.

This module knows no block of ours by name: the framework imports nothing of the domain.
"""

from __future__ import annotations

import difflib
import importlib
from functools import cache, lru_cache
from importlib import metadata

from ultrafine.runtime.block import Block

GROUP = "ultrafine.blocks"


class UnknownBlockType(LookupError):
    """A type name that no registered block has; ``suggestion`` is the closest one."""

    def __init__(self, name: str, suggestion: str | None, detail: str = "") -> None:
        hint = f" (did you mean {suggestion!r}?)" if suggestion else ""
        super().__init__(f"unknown block type {name!r}{hint}{detail}")
        self.suggestion = suggestion


def type_name(cls: type[Block]) -> str:
    return cls.__dict__.get("TYPE", cls.__name__)


#: block modules skipped for a missing outside package: module -> reason
SKIPPED: dict[str, str] = {}


@cache  # one scan of the installed distributions, not one per type looked up
def _entry_points() -> tuple[dict[str, metadata.EntryPoint], list[metadata.EntryPoint]]:
    """The group's entry points: those naming one class, by type name; those naming a module."""
    by_type: dict[str, metadata.EntryPoint] = {}
    modules: list[metadata.EntryPoint] = []
    for ep in metadata.entry_points(group=GROUP):
        if ep.attr:
            by_type.setdefault(ep.name, ep)
        else:
            modules.append(ep)
    return by_type, modules


def _load(ep: metadata.EntryPoint):
    """The entry point's object; None (noted in SKIPPED) if a package outside it is missing."""
    try:
        return ep.load()
    except ModuleNotFoundError as exc:
        ours = ep.module.split(".")[0]
        if exc.name is None or exc.name.split(".")[0] == ours:
            raise  # the module itself is missing: a broken install, a real error
        SKIPPED[ep.module] = f"needs {exc.name!r}, which is not installed"
        return None


def _blocks_of(module) -> dict[str, type[Block]]:
    """The block classes a module defines (not those it imports), by type name."""
    found = {}
    for obj in vars(module).values():
        if isinstance(obj, type) and issubclass(obj, Block) and obj is not Block:
            if obj.__module__ == module.__name__:
                found[type_name(obj)] = obj
    return found


def _checked(name: str, ep: metadata.EntryPoint, obj) -> type[Block]:
    if not (isinstance(obj, type) and issubclass(obj, Block)):
        raise TypeError(f"entry point {name} = {ep.value!r} ({GROUP}) is not a Block subclass")
    if type_name(obj) != name:
        raise TypeError(
            f"entry point {name} = {ep.value!r} ({GROUP}) names a block of type "
            f"{type_name(obj)!r}: the entry point's name must be its type"
        )
    return obj


@cache
def _by_name(name: str) -> type[Block] | None:
    by_type, _ = _entry_points()
    ep = by_type.get(name)
    if ep is None:
        return None
    obj = _load(ep)
    return None if obj is None else _checked(name, ep, obj)


@lru_cache(maxsize=1)
def _module_plugins() -> dict[str, type[Block]]:
    found: dict[str, type[Block]] = {}
    for ep in _entry_points()[1]:
        module = _load(ep)
        for name, cls in ({} if module is None else _blocks_of(module)).items():
            _add(found, name, cls)
    return found


def _add(found: dict[str, type[Block]], name: str, cls: type[Block]) -> None:
    """Register ``cls`` as ``name``; two classes under one type name are an error."""
    if name in found and found[name] is not cls:
        raise TypeError(
            f"block type {name!r} is defined by both {found[name].__module__} "
            f"and {cls.__module__}"
        )
    found[name] = cls


def builtin_blocks() -> dict[str, type[Block]]:
    """Every registered block class, by type name (this loads every block module)."""
    found = {name: cls for name in _entry_points()[0] if (cls := _by_name(name)) is not None}
    for name, cls in _module_plugins().items():
        _add(found, name, cls)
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
    cls = _by_name(name) or _module_plugins().get(name)
    if cls is not None:
        return cls
    by_type, _ = _entry_points()
    if name in by_type:  # registered, but its module needs a missing package
        why = SKIPPED.get(by_type[name].module, "could not be loaded")
        raise UnknownBlockType(name, None, f": its module {by_type[name].module} {why}")
    known = sorted(set(by_type) | set(_module_plugins()))
    close = difflib.get_close_matches(name, known, n=1, cutoff=0.5)
    if not close:
        lowered = {k.lower(): k for k in known}
        close = [lowered[name.lower()]] if name.lower() in lowered else []
    skipped = "".join(f"; {m} was skipped: it {why}" for m, why in sorted(SKIPPED.items()))
    raise UnknownBlockType(name, close[0] if close else None, skipped)
