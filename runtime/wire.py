"""The wire encoding of messages (documented in docs/wire-format.md).

Layout of one encoded message, all integers little-endian::

    0        4 bytes   magic b"UFW1"
    4        4 bytes   uint32 H: length of the JSON header in bytes
    8        H bytes   JSON header, UTF-8
    ...      padding   zero bytes up to the first array offset
    offset   raw bytes of each numpy array field, C order, each 64-byte aligned

The header is ``{"type": TYPE_NAME, "version": N, "fields": {...}, "arrays":
{name: {"dtype": ..., "shape": [...], "offset": O, "nbytes": B}}}``. ``dtype`` is a
numpy type string such as ``"<f8"``, or for structured arrays a dict
``{"names": [...], "formats": [...], "offsets": [...], "itemsize": n}`` for
``numpy.dtype`` (a sub-array format is written ``[base, shape]``: make it a tuple).
No pickle, ever: only JSON and raw buffers.
Decoding returns arrays that are read-only views into the received buffer.
"""

from __future__ import annotations

import dataclasses
import json
import struct
from typing import Any

import numpy as np

from ultrafine.runtime.messages import Message, message_type

MAGIC = b"UFW1"
ALIGN = 64
_PREFIX = struct.Struct("<4sI")


class WireError(ValueError):
    """A payload that is not a valid ultrafine message; says what and at which byte."""


def dtype_to_json(dtype: np.dtype) -> Any:
    """A dtype as the header writes it: a type string, or a record's names and formats."""
    if dtype.fields is None:
        if dtype.hasobject:
            raise WireError(f"object arrays cannot be encoded (dtype {dtype})")
        return dtype.str
    names = list(dtype.names)
    formats = []
    for name in names:
        field = dtype.fields[name][0]
        if field.hasobject or field.base.fields is not None:  # nested records, even in sub-arrays
            raise WireError(f"structured field {name!r} of dtype {field} cannot be encoded")
        formats.append([field.base.str, list(field.shape)] if field.shape else field.str)
    offsets = [dtype.fields[name][1] for name in names]
    return {"names": names, "formats": formats, "offsets": offsets, "itemsize": dtype.itemsize}


def _dtype_from_json(spec: Any) -> np.dtype:
    if isinstance(spec, str):
        return np.dtype(spec)
    formats = [f if isinstance(f, str) else (f[0], tuple(f[1])) for f in spec["formats"]]
    return np.dtype({**spec, "formats": formats})


def _plain(value: Any, where: str) -> Any:
    """Convert numpy scalars and tuples to JSON-able Python values."""
    if isinstance(value, np.generic):
        item = value.item()
        if not isinstance(item, (bool, int, float, str)):
            raise WireError(f"{where}: numpy {value.dtype} values cannot be encoded")
        return item
    if isinstance(value, tuple):
        return [_plain(v, where) for v in value]
    if isinstance(value, list):
        return [_plain(v, where) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v, where) for k, v in value.items()}
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise WireError(f"{where}: values of type {type(value).__name__} cannot be encoded")


def encode(msg: Message) -> bytearray:
    """Encode ``msg``; the only copy of array data is into the returned buffer."""
    cls = type(msg)
    fields: dict[str, Any] = {}
    arrays: list[tuple[str, np.ndarray]] = []
    for f in dataclasses.fields(msg):
        value = getattr(msg, f.name)
        if isinstance(value, np.ndarray):
            # ascontiguousarray makes 0-d arrays 1-d: keep the shape
            arrays.append((f.name, np.ascontiguousarray(value).reshape(value.shape)))
        else:
            fields[f.name] = _plain(value, f"{cls.TYPE_NAME}.{f.name}")
    array_specs: dict[str, dict[str, Any]] = {}
    # Offsets depend on the header length, which depends on the offsets: iterate to a fixpoint.
    header_len_guess = 0
    while True:
        offset = _align(_PREFIX.size + header_len_guess)
        for name, arr in arrays:
            array_specs[name] = {
                "dtype": dtype_to_json(arr.dtype),
                "shape": list(arr.shape),
                "offset": offset,
                "nbytes": arr.nbytes,
            }
            offset = _align(offset + arr.nbytes)
        header = json.dumps(
            {
                "type": cls.TYPE_NAME,
                "version": cls.VERSION,
                "fields": fields,
                "arrays": array_specs,
            },
            separators=(",", ":"),
        ).encode()
        if len(header) <= header_len_guess:
            break
        header_len_guess = len(header) + 16
    header = header.ljust(header_len_guess)  # JSON allows trailing whitespace
    end = max([s["offset"] + s["nbytes"] for s in array_specs.values()], default=0)
    out = bytearray(max(end, _PREFIX.size + len(header)))
    _PREFIX.pack_into(out, 0, MAGIC, len(header))
    out[_PREFIX.size : _PREFIX.size + len(header)] = header
    view = memoryview(out)
    for name, arr in arrays:
        start = array_specs[name]["offset"]
        view[start : start + arr.nbytes] = arr.reshape(-1).view(np.uint8)
    return out


def _align(n: int) -> int:
    return (n + ALIGN - 1) // ALIGN * ALIGN


def decode_header(buf: bytes | bytearray | memoryview) -> dict[str, Any]:
    """Parse and check the prefix and JSON header of an encoded message."""
    if len(buf) < _PREFIX.size:
        raise WireError(f"payload of {len(buf)} bytes is shorter than the 8-byte prefix")
    magic, header_len = _PREFIX.unpack_from(buf, 0)
    if magic != MAGIC:
        raise WireError(f"byte 0: expected magic {MAGIC!r}, found {bytes(magic)!r}")
    if _PREFIX.size + header_len > len(buf):
        raise WireError(
            f"byte 4: header length {header_len} runs past the end of a {len(buf)}-byte payload"
        )
    try:
        header = json.loads(bytes(buf[_PREFIX.size : _PREFIX.size + header_len]))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise WireError(f"byte {_PREFIX.size}: header is not valid JSON ({exc})") from None
    if not isinstance(header, dict) or not {"type", "version", "fields", "arrays"} <= set(header):
        raise WireError("byte 8: header must be an object with type, version, fields, arrays")
    return header


def decode(buf: bytes | bytearray | memoryview) -> Message:
    """Decode one message; array fields are read-only views into ``buf``."""
    header = decode_header(buf)
    type_name, version = header["type"], header["version"]
    if not isinstance(type_name, str):
        raise WireError(f"header: type must be a string, got {type_name!r}")
    try:
        cls = message_type(type_name)
    except KeyError:
        raise WireError(f"unknown message type {type_name!r}") from None
    if isinstance(version, bool) or not isinstance(version, int):
        raise WireError(f"header: {type_name} version must be an integer, got {version!r}")
    if version != cls.VERSION:
        raise WireError(
            f"{type_name} version {version} on the wire, this reader knows version {cls.VERSION}"
        )
    if not isinstance(header["fields"], dict) or not isinstance(header["arrays"], dict):
        raise WireError("header: fields and arrays must be objects")
    values = dict(header["fields"])
    for name, spec in header["arrays"].items():
        if name in values:
            raise WireError(f"header: {name!r} is both a field and an array")
        values[name] = _array(buf, name, spec)
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise WireError(f"{type_name} has no fields {unknown}")
    return cls(**values)


def _array(buf: bytes | bytearray | memoryview, name: str, spec: Any) -> np.ndarray:
    """The read-only view of one array described in the header, after checking it fits."""
    try:
        dtype = _dtype_from_json(spec["dtype"])
        shape = tuple(spec["shape"])
        offset, nbytes = spec["offset"], spec["nbytes"]
        if not all(isinstance(d, int) and not isinstance(d, bool) and d >= 0 for d in shape):
            raise WireError(f"array {name!r}: shape must be non-negative integers, got {shape}")
        if not isinstance(offset, int) or offset < 0:
            raise WireError(f"array {name!r}: bad offset {offset!r}")
        count = 1
        for d in shape:
            count *= d  # Python ints: no overflow
        if count * dtype.itemsize != nbytes:
            raise WireError(
                f"array {name!r}: shape {list(shape)} of {dtype} is "
                f"{count * dtype.itemsize} bytes, header says {nbytes}"
            )
        if offset + nbytes > len(buf):
            raise WireError(
                f"byte {offset}: array {name!r} of {nbytes} bytes runs past the end of a "
                f"{len(buf)}-byte payload"
            )
        arr = np.frombuffer(buf, dtype=dtype, count=count, offset=offset).reshape(shape)
    except WireError:
        raise
    except (KeyError, TypeError, ValueError) as exc:
        raise WireError(f"array {name!r}: bad descriptor {spec!r} ({exc})") from None
    arr.flags.writeable = False
    return arr
