"""JSON mirrors of recorded messages, for tools such as Foxglove that plot JSON channels.

A mirror message is the message's plain fields and its small arrays (at most
``MAX_ARRAY_ITEMS`` elements, as nested lists) as strict JSON: NaN and infinities become
``null``. Its schema is a JSON Schema (encoding ``jsonschema``) built from the message class.
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import numpy as np

from ultrafine.runtime.messages import Message

MESSAGE_ENCODING = "json"
SCHEMA_ENCODING = "jsonschema"
MAX_ARRAY_ITEMS = 64
_JSON_TYPES = {"int": "integer", "float": "number", "bool": "boolean", "str": "string"}


def _strict(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _strict(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        return _strict(value.item())
    return value


def mirror(msg: Message) -> bytes:
    """The JSON mirror of ``msg`` (large and structured arrays are left out)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(msg):
        value = getattr(msg, f.name)
        if isinstance(value, np.ndarray):
            if value.dtype.fields is not None or value.size > MAX_ARRAY_ITEMS:
                continue
            if value.dtype.kind not in "biuf":
                continue
            value = value.tolist()
        out[f.name] = _strict(value)
    return json.dumps(out, separators=(",", ":"), allow_nan=False).encode()


def json_schema(cls: type[Message]) -> bytes:
    """A JSON Schema of the mirror of ``cls`` messages."""
    props: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        kind = _JSON_TYPES.get(str(f.type))
        props[f.name] = {"type": [kind, "null"]} if kind else {}
    doc = {"title": cls.TYPE_NAME, "type": "object", "properties": props}
    return json.dumps(doc).encode()
