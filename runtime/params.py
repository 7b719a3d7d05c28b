"""Block parameters: a typed, documented, range-checked schema declared on the block class.

    class Gain(Block):
        k = Param(1.0, doc="gain applied to the input", unit="", min=-100, max=100)

Inside the block, ``self.k`` reads the value; parameters are immutable while the
graph runs. Validation happens when the graph is built, before anything runs.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

_UNSET = object()


class ParamError(ValueError):
    """A parameter value that does not fit its schema."""


@dataclasses.dataclass
class Param:
    """One block parameter.

    ``type`` defaults to the type of ``default``; a ``default`` of ``REQUIRED`` makes the
    parameter mandatory: the graph must give it a value that is not null or blank, and
    ``ultrafine check`` says so before anything runs. ``min``/``max`` bound numbers
    (inclusive); ``gt``/``lt`` are strict bounds; ``choices`` lists the allowed values.
    ``unit`` and ``doc`` are shown by ``ultrafine blocks``.
    """

    default: Any = _UNSET
    doc: str = ""
    unit: str = ""
    type: type | None = None
    min: float | None = None
    max: float | None = None
    gt: float | None = None
    lt: float | None = None
    choices: tuple | None = None
    name: str = ""

    def __post_init__(self) -> None:
        if self.type is None:
            if self.default is _UNSET or self.default is None:
                raise TypeError("Param needs a type= when it has no default")
            self.type = type(self.default)
        if self.choices is not None:
            self.choices = tuple(self.choices)

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, instance: Any, owner: type | None = None) -> Any:
        if instance is None:
            return self
        return instance._params[self.name]

    def __set__(self, instance: Any, value: Any) -> None:
        raise AttributeError(f"parameter {self.name!r} is read-only while the graph runs")

    @property
    def required(self) -> bool:
        return self.default is _UNSET

    def type_name(self) -> str:
        return self.type.__name__

    def coerce(self, value: Any) -> Any:
        """Return ``value`` converted to this parameter's type, or raise ParamError."""
        t = self.type
        if value is None and self.default is None:
            return None
        if self.required and not given(value):
            raise ParamError("is required and was not given (null or empty)")
        if t is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParamError(f"expected a number, got {_show(value)}")
            value = float(value)
            if math.isnan(value):
                raise ParamError("expected a number, got NaN")
        elif t is int:
            if isinstance(value, bool) or not isinstance(value, int):
                if isinstance(value, float) and value.is_integer():
                    value = int(value)
                else:
                    raise ParamError(f"expected an integer, got {_show(value)}")
        elif t is bool:
            if not isinstance(value, bool):
                raise ParamError(f"expected true or false, got {_show(value)}")
        elif t is str:
            if not isinstance(value, str):
                raise ParamError(f"expected a string, got {_show(value)}")
        elif t is list:
            if not isinstance(value, list):
                raise ParamError(f"expected a list, got {_show(value)}")
        elif t is dict:
            if not isinstance(value, dict):
                raise ParamError(f"expected a mapping, got {_show(value)}")
        elif not isinstance(value, t):
            raise ParamError(f"expected {t.__name__}, got {_show(value)}")
        self.check_range(value)
        return value

    def check_range(self, value: Any) -> None:
        if self.choices is not None and value not in self.choices:
            raise ParamError(f"{_show(value)} is not one of {', '.join(map(str, self.choices))}")
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            unit = f" {self.unit}" if self.unit else ""
            if self.min is not None and value < self.min:
                raise ParamError(f"{value}{unit} is below the minimum {self.min}{unit}")
            if self.max is not None and value > self.max:
                raise ParamError(f"{value}{unit} is above the maximum {self.max}{unit}")
            if self.gt is not None and not value > self.gt:
                raise ParamError(f"{value}{unit} must be greater than {self.gt}{unit}")
            if self.lt is not None and not value < self.lt:
                raise ParamError(f"{value}{unit} must be less than {self.lt}{unit}")

    def describe(self) -> dict[str, Any]:
        """A JSON-able description for ``ultrafine blocks --json``."""
        out: dict[str, Any] = {"type": self.type_name(), "doc": self.doc, "unit": self.unit}
        out["required"] = self.required
        if not self.required:
            out["default"] = self.default
        for key in ("min", "max", "gt", "lt"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        if self.choices is not None:
            out["choices"] = list(self.choices)
        return out


REQUIRED = _UNSET


def given(value: Any) -> bool:
    """A value that says something: not null and not an empty or blank string."""
    return value is not None and not (isinstance(value, str) and not value.strip())


def _show(value: Any) -> str:
    return f"{value!r} ({type(value).__name__})"
