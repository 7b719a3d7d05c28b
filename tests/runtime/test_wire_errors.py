"""Bad payloads give clear WireErrors with byte offsets, never a crash or a guess."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from wire_util import Arrays, Kinds, header_of, payload, vector_header

from ultrafine.runtime.wire import WireError, decode, encode

# ---- errors -------------------------------------------------------------------------------

GOOD = bytes(encode(Arrays(t_us=5, a=np.arange(10.0), after=1)))


@pytest.mark.parametrize("n", [0, 1, 4, 7])
def test_payload_shorter_than_the_prefix(n):
    with pytest.raises(WireError, match=f"payload of {n} bytes is shorter than the 8-byte prefix"):
        decode(GOOD[:n])


@pytest.mark.parametrize("magic", [b"UFW2", b"\0\0\0\0", b"ufw1", b'{"ty'])
def test_wrong_magic(magic):
    with pytest.raises(WireError, match=r"byte 0: expected magic b'UFW1', found b'"):
        decode(magic + GOOD[4:])


def test_header_running_past_the_end():
    h = struct.unpack_from("<I", GOOD, 4)[0]
    for cut in (8, 9, 8 + h - 1):
        with pytest.raises(
            WireError, match=f"byte 4: header length {h} runs past the end of a {cut}-byte"
        ):
            decode(GOOD[:cut])
    with pytest.raises(WireError, match="byte 4: header length 4294967295 runs past"):
        decode(b"UFW1" + b"\xff\xff\xff\xff" + GOOD[8:])


@pytest.mark.parametrize(
    "text", [b"{x}", b"", b'{"type": "a"', b"\xff\xfe", b"[1, 2", b"null null"]
)
def test_header_that_is_not_json(text):
    buf = struct.pack("<4sI", b"UFW1", len(text)) + text
    with pytest.raises(WireError, match="byte 8: header is not valid JSON"):
        decode(buf)


@pytest.mark.parametrize(
    "header",
    [
        [1, 2],
        "text",
        None,
        {"type": "ultrafine/Scalar", "version": 1, "fields": {}},
        {"version": 1, "fields": {}, "arrays": {}},
    ],
)
def test_header_that_is_not_a_message_header(header):
    with pytest.raises(WireError, match="byte 8: header must be an object with type, version"):
        decode(payload(header))


def test_unknown_type():
    header = {"type": "no/SuchType", "version": 1, "fields": {}, "arrays": {}}
    with pytest.raises(WireError, match="unknown message type 'no/SuchType'"):
        decode(payload(header))


@pytest.mark.parametrize("version", [0, 2, 5, 100, -1])
def test_a_version_the_reader_does_not_know_is_refused(version):
    header = {"type": "wireunit/Kinds", "version": version, "fields": {}, "arrays": {}}
    with pytest.raises(
        WireError,
        match=f"wireunit/Kinds version {version} on the wire, this reader knows version 4",
    ):
        decode(payload(header))
    assert decode(payload({**header, "version": 4})) == Kinds()


@pytest.mark.parametrize("version", [1.5, "4", True])
def test_a_version_that_is_not_an_integer_is_refused(version):
    header = {"type": "wireunit/Kinds", "version": version, "fields": {}, "arrays": {}}
    with pytest.raises(WireError, match="wireunit/Kinds version must be an integer"):
        decode(payload(header))


def test_fields_the_type_does_not_have_are_refused():
    header = {"type": "ultrafine/Scalar", "version": 1, "fields": {"zz": 1, "aa": 2}, "arrays": {}}
    with pytest.raises(WireError, match=r"ultrafine/Scalar has no fields \['aa', 'zz'\]"):
        decode(payload(header))


def test_truncated_array_data():
    _, header = header_of(GOOD)
    offset = header["arrays"]["a"]["offset"]
    for cut in (len(GOOD) - 1, offset + 1, offset):
        with pytest.raises(
            WireError,
            match=f"byte {offset}: array 'a' of 80 bytes runs past the end of a {cut}-byte payload",
        ):
            decode(GOOD[:cut])


def test_array_descriptor_running_past_the_end():
    spec = {"dtype": "<f8", "shape": [4, 4], "offset": 192, "nbytes": 128}
    buf = payload(vector_header(spec)).ljust(192 + 127, b"\0")
    with pytest.raises(
        WireError, match="byte 192: array 'values' of 128 bytes runs past the end of a 319-byte"
    ):
        decode(buf)
    far = payload(vector_header({**spec, "offset": 10**9})).ljust(400, b"\0")
    with pytest.raises(WireError, match="byte 1000000000: array 'values'"):
        decode(far)


@pytest.mark.parametrize(
    "spec",
    [
        {"dtype": "not-a-dtype", "shape": [1], "offset": 192, "nbytes": 8},
        {"dtype": {"names": ["a"]}, "shape": [1], "offset": 192, "nbytes": 8},
        {"shape": [1], "offset": 192, "nbytes": 8},
        {"dtype": "<f8", "offset": 192, "nbytes": 8},
        {"dtype": "<f8", "shape": [1], "nbytes": 8},
        {"dtype": "<f8", "shape": [1], "offset": -64, "nbytes": 8},
        {"dtype": "<f8", "shape": "ab", "offset": 192, "nbytes": 8},
        [1, 2],
    ],
)
def test_bad_array_descriptors(spec):
    with pytest.raises(WireError, match="array 'values'"):
        decode(payload(vector_header(spec)).ljust(256, b"\0"))


@pytest.mark.parametrize(
    "header",
    [
        vector_header({"dtype": "<f8", "shape": [-1], "offset": 192, "nbytes": 8}),
        vector_header({"dtype": "<f8", "shape": [2, -1], "offset": 192, "nbytes": 8}),
        vector_header({"dtype": "<f8", "shape": [-1, -1], "offset": 192, "nbytes": 8}),
        vector_header({"dtype": "<f8", "shape": [2**32, 2**32], "offset": 192, "nbytes": 8}),
        {"type": "ultrafine/Vector", "version": 1, "fields": {}, "arrays": [1]},
        {"type": ["ultrafine/Vector"], "version": 1, "fields": {}, "arrays": {}},
    ],
    ids=[
        "shape-minus-1",
        "shape-2-minus-1",
        "shape-minus-1-minus-1",
        "overflowing-shape",
        "arrays-not-object",
        "type-not-string",
    ],
)
def test_malformed_headers_raise_wire_error(header):
    with pytest.raises(WireError):
        decode(payload(header).ljust(256, b"\0"))


def test_wire_error_is_a_value_error():
    assert issubclass(WireError, ValueError)
