"""The summary table printed at the end of a run."""

from __future__ import annotations

from ultrafine.runtime.execution.progress import format_metric, summary_table

RUN = {
    "status": "ok",
    "graph_time_s": 20.0,
    "wall_s": 7.0,
    "realtime_factor": 2.86,
    "messages": 1200,
    "blocks": {},
    "edges": {},
    "problems": [],
}


def test_counts_print_as_integers_and_other_values_to_six_digits():
    metrics = {"events": 1931270.0, "batches": 200, "sigma_x_arcsec": 1.4889392051194428}
    lines = summary_table(RUN, metrics).splitlines()
    assert "    events          1931270" in lines
    assert "    batches         200" in lines
    assert "    sigma_x_arcsec  1.48894" in lines


def test_format_metric():
    assert format_metric(1931270.0) == "1931270" and format_metric(-2.0) == "-2"
    assert format_metric(1605537493718345) == "1605537493718345"  # an int stays exact
    assert format_metric(0.5) == "0.5" and format_metric(1e-8) == "1e-08"
    assert format_metric(12345678.9) == "1.23457e+07"
    assert format_metric(1e20) == "1e+20"  # beyond a float's exact integers
    assert format_metric(float("nan")) == "nan" and format_metric(float("inf")) == "inf"
    assert format_metric(True) == "True" and format_metric(None) == "None"
