"""A message type's published schema: units from the names, dtypes and shapes from the
declarations, and a clear error for a field declared without a meaning."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from ultrafine.runtime.message_schema import SchemaError, as_markdown, schema, unit_of
from ultrafine.runtime.messages import Message, array, message, scalar

POINT = np.dtype([("x", "<f4"), ("y", "<f4"), ("rgb", "u1", (3,))])


@message
class Probe(Message):
    """A probe. Its second paragraph is not the summary.

    More text: the second paragraph."""

    TYPE_NAME = "test-schema/Probe"
    VERSION = 4
    rate_hz: float = scalar(1.0, "how often")
    speed_px_s: float = scalar(0.0, "how fast")
    name: str = scalar("", "what")
    flags: Any = scalar(None, "a JSON list")
    gains: Any = array("<f8", "(2, 2)", "a matrix", unit="px/um")
    points: Any = array(POINT, "(n,)", "records")


@message
class Undeclared(Message):
    TYPE_NAME = "test-schema/Undeclared"
    oops_um: float = 0.0


def test_units_follow_the_names_suffix_longest_first():
    assert [unit_of(n) for n in ("x_px", "cov_px2", "vx_px_s", "t_us", "dt_s", "count")] == [
        "px", "px^2", "px/s", "us", "s", ""]  # fmt: skip


def test_a_schema_gives_each_field_its_kind_dtype_shape_unit_and_meaning():
    s = schema(Probe)
    summary = "A probe. Its second paragraph is not the summary."
    assert (s["type"], s["version"], s["doc"]) == ("test-schema/Probe", 4, summary)
    fields = {f["name"]: f for f in s["fields"]}
    assert list(fields) == ["t_us", "rate_hz", "speed_px_s", "name", "flags", "gains", "points"]
    assert fields["rate_hz"] == {"name": "rate_hz", "kind": "scalar", "dtype": "float",
                                 "shape": "", "unit": "Hz", "doc": "how often"}  # fmt: skip
    assert fields["speed_px_s"]["unit"] == "px/s"
    assert (fields["name"]["dtype"], fields["flags"]["dtype"]) == ("string", "json")
    assert fields["gains"] == {"name": "gains", "kind": "array", "dtype": "<f8",
                               "shape": "(2, 2)", "unit": "px/um", "doc": "a matrix"}  # fmt: skip
    record = fields["points"]["dtype"]  # as the wire header writes a structured dtype
    assert record["names"] == ["x", "y", "rgb"] and record["itemsize"] == POINT.itemsize
    assert r"`record {x: <f4, y: <f4, rgb: \|u1(3,)} (11 bytes)`" in as_markdown([s])


def test_a_field_without_a_meaning_is_an_error_naming_it():
    with pytest.raises(SchemaError, match=r"Undeclared\.oops_um is declared without"):
        schema(Undeclared)
