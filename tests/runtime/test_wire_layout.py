"""The wire encoding's byte layout (prefix, alignment) and its zero-copy decoding."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
from wire_util import STARS, Arrays, header_of, vector_header

from ultrafine.runtime.messages import Scalar, Vector
from ultrafine.runtime.wire import ALIGN, MAGIC, decode, encode

# ---- layout -------------------------------------------------------------------------------


def test_prefix_is_magic_and_little_endian_header_length():
    buf = encode(Scalar(t_us=1, value=2.0))
    assert buf[:4] == MAGIC == b"UFW1"
    h = int.from_bytes(buf[4:8], "little")
    assert len(buf) == 8 + h  # no arrays: the payload ends with the header
    header = bytes(buf[8:])
    assert json.loads(header)["type"] == "ultrafine/Scalar"
    assert header.rstrip(b" ") == header.rstrip()  # padding, if any, is spaces


@pytest.mark.parametrize("sizes", [[1], [64], [65], [3, 0, 200], [1000, 63, 64]])
def test_array_offsets_are_64_byte_aligned_in_field_order_and_zero_padded(sizes):
    arrays = {
        name: np.arange(n, dtype="u1") for name, n in zip("abc"[: len(sizes)], sizes, strict=True)
    }
    buf = bytes(encode(Arrays(**arrays)))
    h, header = header_of(buf)
    assert ALIGN == 64
    specs = [header["arrays"][name] for name in "abc"[: len(sizes)]]
    end = 8 + h
    for n, spec in zip(sizes, specs, strict=True):
        assert spec["offset"] % 64 == 0
        assert spec["offset"] >= end and spec["nbytes"] == n
        assert set(buf[end : spec["offset"]]) <= {0}  # zeros between header/arrays
        assert buf[spec["offset"] : spec["offset"] + n] == np.arange(n, dtype="u1").tobytes()
        end = spec["offset"] + n
    assert len(buf) == max(8 + h, end)  # the payload ends with the last array


def test_alignment_holds_whatever_the_header_length():
    for n in range(0, 300, 7):  # header lengths cross many 64-byte boundaries
        buf = encode(Arrays(a=np.arange(3.0), b=np.arange(5.0), after=10**n))
        h, header = header_of(buf)
        offsets = [s["offset"] for s in header["arrays"].values()]
        assert all(o % 64 == 0 and o >= 8 + h for o in offsets)
        out = decode(bytes(buf))
        assert out.after == 10**n
        np.testing.assert_array_equal(out.b, np.arange(5.0))


def test_a_payload_written_by_hand_from_the_spec_decodes():
    values = np.array([1.0, -2.5, 3.25], "<f8")
    header = vector_header({"dtype": "<f8", "shape": [3], "offset": 192, "nbytes": 24})
    header["fields"]["t_us"] = 77
    text = json.dumps(header).encode() + b"   "
    buf = struct.pack("<4sI", b"UFW1", len(text)) + text
    buf = buf.ljust(192, b"\0") + values.tobytes()
    msg = decode(buf)
    assert type(msg) is Vector and msg.t_us == 77
    np.testing.assert_array_equal(msg.values, values)


# ---- zero copy ----------------------------------------------------------------------------


def test_decoded_arrays_are_views_into_the_buffer():
    buf = bytes(encode(Arrays(a=np.arange(100.0), b=np.zeros((3, 4), STARS))))
    raw = np.frombuffer(buf, np.uint8)
    out = decode(buf)
    for arr in (out.a, out.b):
        assert np.shares_memory(arr, raw)
        base = arr
        while isinstance(base, np.ndarray):
            base = base.base
        assert base is buf  # the array keeps the payload alive, nothing else
    _, header = header_of(buf)
    start = out.a.__array_interface__["data"][0] - raw.__array_interface__["data"][0]
    assert start == header["arrays"]["a"]["offset"]


def test_decoded_arrays_of_a_bytes_payload_are_read_only():
    out = decode(bytes(encode(Arrays(a=np.arange(4)))))
    assert not out.a.flags.writeable
    with pytest.raises(ValueError):
        out.a[0] = 1


def test_decoding_works_on_a_memoryview_without_copying():
    buf = bytes(encode(Arrays(a=np.arange(10))))
    out = decode(memoryview(buf))
    np.testing.assert_array_equal(out.a, np.arange(10))
    assert np.shares_memory(out.a, np.frombuffer(buf, np.uint8))


def test_decoding_a_bytearray_shares_its_memory():
    buf = encode(Arrays(a=np.arange(10)))
    out = decode(buf)
    assert np.shares_memory(out.a, np.frombuffer(buf, np.uint8))


def test_decoded_arrays_are_read_only_whatever_the_buffer():
    out = decode(encode(Arrays(a=np.arange(4))))
    assert not out.a.flags.writeable


def test_encoding_copies_the_arrays_once():
    a = np.arange(8.0)
    buf = encode(Arrays(a=a))
    a[:] = -1  # the payload does not alias the message's array
    np.testing.assert_array_equal(decode(bytes(buf)).a, np.arange(8.0))
