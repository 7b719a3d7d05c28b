"""The scenario families: each seed is another valid recording graph, and one records."""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest

from ultrafine.drivers.eventfiles.reader import read_all
from ultrafine.drivers.eventfiles.truth_csv import read_truth_csv
from ultrafine.runtime.loading.loader import load_graph
from ultrafine.tools.scenarios import FAMILIES, MORE_FAMILIES, record, scenario

GRAPH = str(resources.files("ultrafine.graphs") / "sim-record-events.yaml")


@pytest.mark.parametrize("family", FAMILIES + MORE_FAMILIES)
def test_every_family_and_seed_is_a_valid_graph_and_seeds_differ(family):
    for seed in (1, 2, 3):
        load_graph(GRAPH, scenario(family, seed))
    assert scenario(family, 1) != scenario(family, 2)
    assert scenario(family, 1) == scenario(family, 1)


def test_an_unknown_family_is_named():
    with pytest.raises(ValueError, match="unknown family 'swing'.*sway"):
        scenario("swing", 1)


def test_a_step_scenario_records_events_and_a_truth_that_jumps(tmp_path):
    folder = record("steps", 1, tmp_path, duration_s=3.0)
    events = read_all(folder / "events.raw")
    t, x, y = read_truth_csv(folder / "truth.csv")
    assert len(events) > 10_000 and t[-1] >= 2_900_000
    jumps = np.hypot(np.diff(x), np.diff(y))  # per 1 ms sample: steps of 5-15 px in 10 ms
    assert jumps.max() > 0.5 and np.ptp(x) + np.ptp(y) > 5
