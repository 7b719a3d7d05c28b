"""The wire encoding (runtime/wire.py): every kind of field and array round-trips."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from wire_util import STARS, Arrays, Kinds, header_of, payload, roundtrip, vector_header

from ultrafine.runtime.messages import Blob, Message, Scalar, Text, Vector
from ultrafine.runtime.wire import WireError, decode, decode_header, encode

# ---- plain fields -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "field, value",
    [
        ("i", 0),
        ("i", -7),
        ("i", 2**62 + 1),
        ("i", 2**80),  # JSON integers are unbounded; Python keeps them exact
        ("f", 0.1),
        ("f", -1.5e-300),
        ("f", 1e308),
        ("f", math.inf),
        ("f", -math.inf),
        ("b", True),
        ("b", False),
        ("s", ""),
        ("s", 'quotes " \\ and\nnewlines\t, unicode: µrad ★ 漢字 \x00'),
        ("items", [1, 2.5, "x", None, True, [1, [2, []]], {"k": [3]}]),
        ("items", []),
        ("table", {"a": 1, "nested": {"b": [1.5, None], "c": {}}, "": "empty key"}),
        ("table", {}),
        ("nothing", None),
    ],
)
def test_plain_fields_round_trip(field, value):
    out = roundtrip(Kinds(t_us=123_456_789, **{field: value}))
    assert getattr(out, field) == value
    assert type(getattr(out, field)) is type(value)
    assert out.t_us == 123_456_789


def test_nan_round_trips_and_is_written_as_bare_nan_like_python_json():
    buf = encode(Kinds(f=math.nan, items=[math.nan, math.inf, -math.inf]))
    text = bytes(buf[8 : 8 + struct.unpack_from("<I", buf, 4)[0]])
    assert b'"f":NaN' in text and b"[NaN,Infinity,-Infinity]" in text
    out = decode(bytes(buf))
    assert math.isnan(out.f)
    assert math.isnan(out.items[0]) and out.items[1:] == [math.inf, -math.inf]


def test_bools_stay_bools_and_ints_stay_ints():
    out = roundtrip(Kinds(i=1, b=True, f=2.0))
    assert out.i == 1 and type(out.i) is int
    assert out.b is True
    assert out.f == 2.0 and type(out.f) is float


def test_numpy_scalars_and_tuples_become_plain_json_values():
    out = roundtrip(
        Kinds(
            i=np.int64(-3),
            f=np.float32(1.5),
            b=np.bool_(True),
            s=np.str_("numpy text"),
            items=(np.uint8(200), (np.float64(0.25), "x")),
            table={"k": np.int16(7)},
        )
    )
    assert (out.i, out.f, out.b, out.s) == (-3, 1.5, True, "numpy text")
    assert type(out.i) is int and type(out.f) is float and out.b is True
    assert out.items == [200, [0.25, "x"]]
    assert out.table == {"k": 7}


def test_dict_keys_arrive_as_strings():
    assert roundtrip(Kinds(table={1: "one", 2.5: "x"})).table == {"1": "one", "2.5": "x"}


@pytest.mark.parametrize("value", [b"bytes", {1, 2}, object(), 1j, [b"nested"], {"k": {3}}])
def test_values_json_cannot_carry_are_refused_not_pickled(value):
    with pytest.raises(WireError, match=r"wireunit/Kinds\.items: values of type \w+ cannot be"):
        encode(Kinds(items=value))


def test_arrays_inside_lists_are_refused():
    with pytest.raises(WireError, match="Kinds.items: values of type ndarray"):
        encode(Kinds(items=[np.arange(3)]))


@pytest.mark.parametrize(
    "value", [np.datetime64("2020-01-01"), np.complex128(1j), np.bytes_(b"x")], ids=str
)
def test_numpy_scalars_json_cannot_carry_are_refused_with_wire_error(value):
    with pytest.raises(WireError):
        encode(Kinds(items=value))


# ---- framework messages -------------------------------------------------------------------


def test_framework_messages_round_trip():
    assert roundtrip(Message(t_us=5)) == Message(t_us=5)
    assert roundtrip(Scalar(t_us=1, value=-2.5)) == Scalar(t_us=1, value=-2.5)
    assert roundtrip(Text(t_us=2, text="hello")) == Text(t_us=2, text="hello")
    vec = roundtrip(Vector(t_us=3, values=np.array([1.0, 2.0])))
    assert type(vec) is Vector and vec.t_us == 3
    np.testing.assert_array_equal(vec.values, [1.0, 2.0])
    blob = roundtrip(Blob(t_us=4, data=np.arange(256, dtype=np.uint8), sent_ns=99))
    assert blob.sent_ns == 99 and blob.data.dtype == np.uint8
    np.testing.assert_array_equal(blob.data, np.arange(256))


def test_an_array_field_may_be_none():
    buf = encode(Vector(t_us=1))
    _, header = header_of(buf)
    assert header["fields"] == {"t_us": 1, "values": None} and header["arrays"] == {}
    assert decode(bytes(buf)).values is None


def test_header_has_type_version_fields_and_arrays():
    _, header = header_of(encode(Kinds(i=3)))
    assert list(header) == ["type", "version", "fields", "arrays"]
    assert header["type"] == "wireunit/Kinds" and header["version"] == 4
    assert list(header["fields"]) == ["t_us", "i", "f", "b", "s", "items", "table", "nothing"]
    assert decode_header(encode(Kinds(i=3))) == header


def test_encoding_is_deterministic():
    msg = Arrays(t_us=9, a=np.arange(10.0), b=np.zeros((2, 3), np.int32), after=1)
    assert encode(msg) == encode(msg)


# ---- arrays -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "dtype",
    ["?", "i1", "<i2", "<i4", "<i8", "u1", "<u2", "<u4", "<u8", "<f2", "<f4", "<f8", "<c8", "<c16"],
)
def test_every_numeric_dtype_round_trips(dtype):
    a = (np.arange(12) % 7).astype(dtype).reshape(3, 4)
    out = roundtrip(Arrays(a=a)).a
    assert out.dtype == a.dtype and out.shape == (3, 4)
    np.testing.assert_array_equal(out, a)


def test_text_bytes_and_time_dtypes_round_trip():
    msg = Arrays(
        a=np.array(["ab", "µ★", ""]),
        b=np.array([b"x", b"yz"]),
        c=np.array(["2026-01-02T03:04:05.000006", "NaT"], dtype="datetime64[us]"),
    )
    out = roundtrip(msg)
    for name in "abc":
        assert getattr(out, name).dtype == getattr(msg, name).dtype
        np.testing.assert_array_equal(getattr(out, name), getattr(msg, name))


def test_big_endian_arrays_keep_their_byte_order():
    a = np.arange(5, dtype=">i4")
    _, header = header_of(encode(Arrays(a=a)))
    assert header["arrays"]["a"]["dtype"] == ">i4"
    out = roundtrip(Arrays(a=a)).a
    assert out.dtype == np.dtype(">i4")
    np.testing.assert_array_equal(out, [0, 1, 2, 3, 4])


@pytest.mark.parametrize("shape", [(7,), (3, 5), (2, 3, 4), (1, 1, 1, 1)])
def test_1d_2d_and_nd_arrays_round_trip(shape):
    a = np.random.default_rng(1).standard_normal(shape)
    out = roundtrip(Arrays(a=a)).a
    assert out.shape == shape
    np.testing.assert_array_equal(out, a)


@pytest.mark.parametrize("value", [np.array(3.5), np.array(7, dtype=np.uint16)], ids=str)
def test_0d_arrays_round_trip_as_0d(value):
    _, header = header_of(encode(Arrays(a=value)))
    assert header["arrays"]["a"]["shape"] == []
    out = roundtrip(Arrays(a=value)).a
    assert out.shape == () and out.dtype == value.dtype and out == value


def test_0d_arrays_keep_their_value_at_least():
    out = roundtrip(Arrays(a=np.array(3.5))).a
    assert out.size == 1 and float(out.reshape(())) == 3.5


def test_a_hand_made_0d_array_decodes_as_0d():
    buf = payload(vector_header({"dtype": "<f8", "shape": [], "offset": 256, "nbytes": 8}))
    buf = buf.ljust(256, b"\0") + struct.pack("<d", 2.25)
    out = decode(buf).values
    assert out.shape == () and out == 2.25


@pytest.mark.parametrize(
    "make",
    [
        lambda m: m[:, ::2],  # strided columns
        lambda m: m[::-1],  # negative stride
        lambda m: m.T,  # transposed
        lambda m: np.asfortranarray(m),  # Fortran order
        lambda m: m[1:3, 1:4],  # a window
        lambda m: np.broadcast_to(m[0], (3, 6)),  # zero stride
    ],
    ids=["strided", "reversed", "transposed", "fortran", "window", "broadcast"],
)
def test_non_contiguous_arrays_are_sent_in_c_order(make):
    a = make(np.arange(24.0).reshape(4, 6))
    assert not a.flags.c_contiguous
    buf = bytes(encode(Arrays(a=a)))
    _, header = header_of(buf)
    spec = header["arrays"]["a"]
    assert spec["shape"] == list(a.shape) and spec["nbytes"] == a.size * 8
    raw = buf[spec["offset"] : spec["offset"] + spec["nbytes"]]
    assert raw == np.ascontiguousarray(a).tobytes()  # C order on the wire
    out = decode(buf).a
    assert out.flags.c_contiguous
    np.testing.assert_array_equal(out, a)


def test_structured_arrays_with_several_fields_round_trip():
    a = np.zeros(5, STARS)
    a["x"], a["y"], a["flux"] = np.arange(5), -np.arange(5), 1e3 * np.arange(5)
    a["id"], a["rgb"] = 100 + np.arange(5), [[i, i + 1, i + 2] for i in range(5)]
    buf = encode(Arrays(a=a))
    _, header = header_of(buf)
    assert header["arrays"]["a"]["dtype"] == {
        "names": ["x", "y", "flux", "id", "rgb"],
        "formats": ["<f4", "<f4", "<f8", "<u4", ["|u1", [3]]],
        "offsets": [0, 4, 8, 16, 20],
        "itemsize": 23,
    }
    out = decode(bytes(buf)).a
    assert out.dtype == STARS
    for name in STARS.names:
        np.testing.assert_array_equal(out[name], a[name])


def test_structured_arrays_keep_padding_offsets_and_itemsize():
    aligned = np.dtype([("flag", "u1"), ("t", "<i8"), ("m", "<f4", (2, 2))], align=True)
    explicit = np.dtype(
        {"names": ["b", "a"], "formats": ["<i2", "<f8"], "offsets": [16, 0], "itemsize": 32}
    )
    for dt in (aligned, explicit):
        a = np.zeros((2, 3), dt)
        for name in dt.names:
            a[name] = 3
        out = roundtrip(Arrays(a=a)).a
        assert out.dtype == dt and out.dtype.itemsize == dt.itemsize and out.shape == (2, 3)
        assert out.tobytes() == a.tobytes()


def test_a_structured_dtype_descriptor_is_what_numpy_takes_once_formats_are_tuples():
    _, header = header_of(encode(Arrays(a=np.zeros(2, STARS))))
    spec = header["arrays"]["a"]["dtype"]
    formats = [f if isinstance(f, str) else (f[0], tuple(f[1])) for f in spec["formats"]]
    assert np.dtype({**spec, "formats": formats}) == STARS


def test_a_sub_array_of_records_is_refused_or_kept():
    dt = np.dtype([("o", [("p", "<i4"), ("q", "<f4")], (2,))])
    try:
        out = roundtrip(Arrays(a=np.zeros(3, dt))).a
    except WireError:
        return  # refusing it, like nested records, is fine too
    assert out.dtype == dt


@pytest.mark.parametrize(
    "a",
    [
        np.zeros(0),
        np.zeros((0, 3), np.int16),
        np.zeros((4, 0)),
        np.zeros(0, STARS),
    ],
    ids=["0", "0x3", "4x0", "structured"],
)
def test_empty_arrays_round_trip(a):
    for msg in (Arrays(a=a), Arrays(a=a, b=np.arange(3)), Arrays(b=np.arange(3), c=a)):
        out = roundtrip(msg)
        got = out.a if msg.a is not None else out.c
        assert got.shape == a.shape and got.dtype == a.dtype and got.size == 0
        if msg.b is not None:
            np.testing.assert_array_equal(out.b, [0, 1, 2])


def test_several_arrays_and_fields_after_them():
    msg = Arrays(t_us=1, a=np.arange(3.0), b=np.ones((2, 2), bool), c=np.arange(65, dtype="u1"))
    out = roundtrip(Arrays(**{**msg.__dict__, "after": 42}))
    assert out.after == 42
    for name in "abc":
        np.testing.assert_array_equal(getattr(out, name), getattr(msg, name))


def test_object_arrays_are_refused():
    with pytest.raises(WireError, match="object arrays cannot be encoded"):
        encode(Arrays(a=np.array([1, "x", None], dtype=object)))
    with pytest.raises(WireError, match="structured field 'o' of dtype object cannot be encoded"):
        encode(Arrays(a=np.zeros(2, [("x", "<f8"), ("o", "O")])))
    with pytest.raises(WireError, match="structured field 'n'"):
        encode(Arrays(a=np.zeros(2, [("n", [("p", "<i4")])])))


def test_object_dtypes_on_the_wire_are_refused():
    for dtype in ("|O", {"names": ["a"], "formats": ["|O"], "offsets": [0], "itemsize": 8}):
        buf = payload(vector_header({"dtype": dtype, "shape": [1], "offset": 256, "nbytes": 8}))
        with pytest.raises(WireError, match="array 'values': bad descriptor"):
            decode(buf.ljust(264, b"\0"))
