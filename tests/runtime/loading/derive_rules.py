"""Derive rules for tests/runtime/loading/test_graph_derive.py (graph_derive.py)."""

from ultrafine.runtime.loading.derive import AUTO, Derived


def double_k(v: dict) -> Derived:
    """m = 2 k where left at auto; a warning when k is above 10; k < 0 is refused."""
    if v["k"] < 0:
        raise ValueError(f"k must be at least 0, got {v['k']}")
    warnings = [f"k {v['k']:g} is above 10"] if v["k"] > 10 else []
    return Derived({"m": 2.0 * v["k"]} if v["m"] == AUTO else {}, warnings)


def gives_nothing(v: dict) -> Derived:
    return Derived({})


def not_derived(v: dict) -> dict:
    return {"m": 1.0}
