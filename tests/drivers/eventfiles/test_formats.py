"""EVT 2.1, DAT, npy / npz / CSV readers, the format table and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from event_fixtures import EVENTS as FIXTURES
from event_fixtures import need

from ultrafine.blocks.messages.events import EVENT_DTYPE
from ultrafine.drivers.eventfiles import EventFileError, open_events
from ultrafine.drivers.eventfiles.evt21 import Evt21Decoder
from ultrafine.drivers.eventfiles.reader import detect_format, read_all
from ultrafine.drivers.eventfiles.writers import write_events
from ultrafine.tools.cli import main as cli_main

DAT = FIXTURES / "ncars_obj_004397_td.dat"


def events(n: int, seed: int = 0, w: int = 640, h: int = 480) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ev = np.zeros(n, dtype=EVENT_DTYPE)
    ev["x"], ev["y"] = rng.integers(0, w, n), rng.integers(0, h, n)
    ev["p"], ev["t"] = rng.integers(0, 2, n), np.cumsum(rng.integers(0, 9, n))
    return ev


def test_dat_fixture():
    with open_events(need(DAT)) as r:
        assert r.format == "DAT"
        ev = np.concatenate(list(r))
    assert len(ev) == (DAT.stat().st_size - 93) // 8 == 4407
    assert ev[:2].tolist() == [(6, 18, 1, 0), (42, 35, 0, 66)]
    assert np.all(np.diff(ev["t"]) >= 0)
    assert ev["x"].max() < 304 and ev["y"].max() < 240
    assert np.array_equal(read_all(DAT, chunk_bytes=13), ev)


def test_dat_truncated_and_bad_type(tmp_path):
    data = need(DAT).read_bytes()
    (tmp_path / "cut.dat").write_bytes(data[:-3])
    with pytest.raises(EventFileError) as err:
        read_all(tmp_path / "cut.dat")
    assert err.value.offset == 93 + 8 * 4406 and "cut.dat" in str(err.value)
    (tmp_path / "t.dat").write_bytes(data[:91] + b"\x0a\x10" + data[93:])
    with pytest.raises(EventFileError, match="unsupported DAT events.*size 16"):
        open_events(tmp_path / "t.dat")


def w21(typ, ts=0, x=0, y=0, valid=0, legacy=False) -> int:
    hi = (typ << 28) | (ts << 22) | (x << 11) | y
    return (valid << 32 | hi) if legacy else (hi << 32 | valid)


def th21(high, legacy=False) -> int:
    return w21(0x8, legacy=legacy) | ((high << 32) if not legacy else high)


@pytest.mark.parametrize("legacy", [False, True])
def test_evt21_masks_triggers_and_loop(tmp_path, legacy):
    words = [
        w21(0x1, 3, 5, 7, 0b1, legacy),  # before any TIME_HIGH: dropped
        th21(10, legacy),
        w21(0x1, 3, 32, 7, (1 << 31) | 0b101, legacy),  # x = 32, 34, 63 at t = 643
        w21(0xA, 4, 0, (2 << 8) | 1, 0, legacy),  # trigger id 2 rising at 644
        w21(0xE, 0, 0, 0, 0xFFFF, legacy), w21(0xF, legacy=legacy),  # skipped
        th21((1 << 28) - 1, legacy),
        th21(0, legacy),  # one loop of 2**34 us
        w21(0x0, 1, 1000, 400, 0b10, legacy),
    ]  # fmt: skip
    fmt = "EVT21;endianness=legacy" if legacy else "EVT21"
    body = np.array(words, dtype="<u8").tobytes()
    p = tmp_path / "a.raw"
    p.write_bytes(f"% evt 2.1\n% format {fmt};width=1280;height=720\n% end\n".encode() + body)
    with open_events(p) as r:
        assert (r.format, r.width, r.height) == ("EVT21", 1280, 720)
        ev = np.concatenate(list(r))
    assert ev.tolist() == [
        (32, 7, 1, 643), (34, 7, 1, 643), (63, 7, 1, 643), (1001, 400, 0, (1 << 34) + 1)
    ]  # fmt: skip
    for chunk in (3, 8, 20):
        assert np.array_equal(read_all(p, chunk_bytes=chunk), ev)
    d = Evt21Decoder(legacy=legacy)
    d.decode(body[:32])
    assert d.triggers.tolist() == [(1, 2, 644)]


def test_header_geometry_contradicted_by_events(tmp_path):
    body = np.array([0x8000, 0x6005, 0x0010, 0x2000 | 700], dtype="<u2").tobytes()
    p = tmp_path / "g.raw"
    p.write_bytes(b"% format EVT3;height=480;width=640\n% end\n" + body)
    with pytest.raises(EventFileError, match="x=700.*640x480") as err:
        read_all(p)
    assert err.value.offset == 41 + 6
    words = [th21(1), w21(0x1, 0, 600, 5, 1 << 20)]  # x = 620 in a 320-wide sensor
    q = tmp_path / "g21.raw"
    q.write_bytes(b"% format EVT21;width=320;height=320\n" + np.array(words, "<u8").tobytes())
    with pytest.raises(EventFileError, match="x=620") as err:
        read_all(q)
    assert err.value.offset == 36 + 8  # header bytes + the first word


def test_npy_npz_csv_round_trip(tmp_path):
    ev = events(5_000, 1)
    np.save(tmp_path / "e.npy", ev)
    write_events(tmp_path / "e.npz", ev, 640, 480)
    lines = ["t,x,y,p", "# comment", *(f"{t},{x},{y},{p}" for x, y, p, t in ev.tolist())]
    (tmp_path / "e.csv").write_text("\n".join(lines) + "\n")
    for name, fmt, geometry in [
        ("e.npy", "NPY", (None, None)),
        ("e.npz", "NPZ", (640, 480)),
        ("e.csv", "CSV", (None, None)),
    ]:
        with open_events(tmp_path / name, chunk_bytes=1000) as r:
            assert (r.format, (r.width, r.height)) == (fmt, geometry)
            parts = list(r)
        assert len(parts) > 1  # chunked, not loaded whole
        assert np.array_equal(np.concatenate(parts), ev), name


def test_npy_other_field_types_and_refusals(tmp_path):
    dt = np.dtype([("t", "<f8"), ("x", "<i4"), ("y", "<i4"), ("p", "i1"), ("extra", "f4")])
    a = np.zeros(3, dt)
    a["t"], a["x"], a["p"] = [1, 2, 3], [4, 5, 6], [0, 1, 1]
    np.save(tmp_path / "a.npy", a)
    assert read_all(tmp_path / "a.npy").tolist() == [(4, 0, 0, 1), (5, 0, 1, 2), (6, 0, 1, 3)]
    np.save(tmp_path / "o.npy", np.array([{"x": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(EventFileError, match="objects"):
        open_events(tmp_path / "o.npy")
    np.save(tmp_path / "f.npy", np.zeros(3))
    with pytest.raises(EventFileError, match="fields x, y, p, t"):
        open_events(tmp_path / "f.npy")
    np.savez(tmp_path / "m.npz", x=np.zeros(2), y=np.zeros(2))
    with pytest.raises(EventFileError, match="no array p, t"):
        open_events(tmp_path / "m.npz")


@pytest.mark.parametrize(
    "text, match",
    [
        ("x,y,p,t\n1,2,0,5\n1,2,oops,6\n", "line 3: expected 4 integers"),
        ("x,y,p,t\n1,2,0,5\n\n1,2,0\n", "line 4: expected 4 integers"),
        ("x,y,p,t\n1,2,3,5\n", "line 2: p=3 out of range"),
        ("a,b,c\n1,2,3\n", "line 1: expected a header"),
        ("", "empty CSV"),
    ],
)
def test_csv_errors_name_the_line(tmp_path, text, match):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(EventFileError, match=match) as err:
        read_all(p)
    assert "bad.csv" in str(err.value)


def test_wrong_extension_unknown_suffix_and_missing_file(tmp_path):
    ev = events(10)
    np.save(tmp_path / "a.npy", ev)
    (tmp_path / "a.raw").write_bytes((tmp_path / "a.npy").read_bytes())
    with pytest.raises(EventFileError, match="wrong extension: the content is NPY, not RAW"):
        open_events(tmp_path / "a.raw")
    (tmp_path / "a.bin").write_bytes((tmp_path / "a.npy").read_bytes())
    assert detect_format(tmp_path / "a.bin").name == "NPY"
    assert np.array_equal(read_all(tmp_path / "a.bin"), ev)
    write_events(tmp_path / "r.raw", ev, 640, 480)
    (tmp_path / "r.evt").write_bytes((tmp_path / "r.raw").read_bytes())
    assert detect_format(tmp_path / "r.evt").name == "RAW"
    (tmp_path / "z.txt").write_bytes(b"hello")
    with pytest.raises(EventFileError, match="unknown event file format '.txt'"):
        open_events(tmp_path / "z.txt")
    with pytest.raises(EventFileError, match="cannot open"):
        open_events(tmp_path / "missing.raw")


@pytest.mark.parametrize("name", ["e.raw", "e.npz", "e.npy", "e.csv"])
def test_inspect_every_format(tmp_path, capsys, name):
    ev = events(2_000, 2)
    p = tmp_path / name
    if name.endswith(".npy"):
        np.save(p, ev)
    elif name.endswith(".csv"):
        p.write_text("x,y,p,t\n" + "".join(f"{x},{y},{q},{t}\n" for x, y, q, t in ev.tolist()))
    else:
        write_events(p, ev, 640, 480)
    assert cli_main(["inspect", str(p), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["events"] == 2_000
    assert (info["t_first_us"], info["t_last_us"]) == (int(ev["t"][0]), int(ev["t"][-1]))
    assert info["format"] in ("EVT3", "NPZ", "NPY", "CSV")


def test_inspect_dat(capsys):
    assert cli_main(["inspect", str(need(DAT)), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert (info["format"], info["events"], info["width"]) == ("DAT", 4407, None)
