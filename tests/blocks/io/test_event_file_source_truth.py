"""The truth CSV (t_us,x_px,y_px): round trip, streaming, and errors naming file and line."""

from __future__ import annotations

import numpy as np
import pytest

from ultrafine.drivers.eventfiles.errors import EventFileError
from ultrafine.drivers.eventfiles.truth_csv import TruthCsvReader, read_truth_csv, write_truth_csv


def test_round_trip_and_streaming_through_times(tmp_path):
    t = np.arange(0, 100_000, 250)
    x, y = np.cos(t / 1e4) * 3, np.sin(t / 1e4) * 3
    write_truth_csv(tmp_path / "t.csv", t, x, y)
    rt, rx, ry = read_truth_csv(tmp_path / "t.csv")
    assert np.array_equal(rt, t) and np.allclose(rx, x, atol=1e-6) and np.allclose(ry, y, atol=1e-6)
    r = TruthCsvReader(tmp_path / "t.csv")
    r.skip_before(10_100)  # keeps 10,000 (the last sample before) for interpolation
    first, _, _ = r.take_through(20_000)
    assert first[0] == 10_000 and first[-1] == 20_000
    nxt, _, _ = r.take_through(20_100)
    assert list(nxt) == [20_250]  # through the first sample at or after 20,100


def test_columns_in_any_order_extra_columns_comments_and_blank_lines(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("# from a motion stage\ny_px,frame,t_us,x_px\n\n1.5,0,100,2.5\n-1,1,200,3\n")
    t, x, y = read_truth_csv(p)
    assert list(t) == [100, 200] and list(x) == [2.5, 3.0] and list(y) == [1.5, -1.0]


@pytest.mark.parametrize(
    "text, match",
    [
        ("", r"at byte 0: empty truth CSV"),
        ("t,x,y\n1,2,3\n", r"at byte 0: line 1: header 't,x,y' lacks column\(s\) t_us, x_px, y_px"),
        ("t_us,x_px,y_px\n0,1,2\n10,abc,2\n", r"at byte 21: line 3: expected numbers"),
        ("t_us,x_px,y_px\n0,1,2\n10,1\n", r"at byte 21: line 3: expected 3 comma-separated values"),
        (
            "t_us,x_px,y_px\n50,1,2\n10,1,2\n",
            r"at byte 22: line 3: time goes back: t_us 10 after 50",
        ),
        ("t_us,x_px,y_px\n0.5,1,2\n", r"at byte 15: line 2: t_us must be a whole number"),
        ("t_us,x_px,y_px\n0,nan,2\n", r"at byte 15: line 2: values must be finite"),
        ("t_us,x_px,y_px\n0,1,2\n\xff\xfe\n", r"at byte 21: line 3: is not UTF-8"),
    ],
)
def test_bad_csv_names_the_file_byte_offset_and_line(tmp_path, text, match):
    p = tmp_path / "bad.csv"
    p.write_bytes(text.encode("latin-1"))
    with pytest.raises(EventFileError, match=r"bad\.csv " + match):
        read_truth_csv(p)


def test_a_missing_csv(tmp_path):
    with pytest.raises(EventFileError, match=r"nope\.csv: cannot open truth CSV"):
        TruthCsvReader(tmp_path / "nope.csv")
