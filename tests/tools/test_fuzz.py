"""tools/fuzz.py: one short seeded round of each fuzz target, summarised."""

from __future__ import annotations

import json

import pytest

from ultrafine.tools import fuzz


def test_one_round_of_every_target_is_summarised(tmp_path, monkeypatch):
    monkeypatch.setattr(fuzz, "FILES", {"wire decoder": fuzz.FILES["wire decoder"]})
    s = fuzz.run(minutes=0.001, examples=5, out=tmp_path)  # one round: the budget is spent
    t = s["targets"]["wire decoder"]
    assert t["rounds"] == 1 and t["examples"] == 5 and t["failures"] == []
    assert json.loads((tmp_path / "fuzz.json").read_text()) == s
    assert "| wire decoder |" in (tmp_path / "fuzz.md").read_text()


def test_a_failing_target_is_reported_with_its_seed(tmp_path):
    bad = tmp_path / "test_bad.py"
    bad.write_text("def test_x():\n    assert False\n")
    r = fuzz.one_round(str(bad), seed=7, examples=1)
    assert r["rc"] != 0 and r["failed"] == 1 and r["seed"] == 7 and "assert False" in r["output"]


def test_bad_budget_is_a_clear_error(tmp_path, capsys):
    with pytest.raises(SystemExit):
        fuzz.main(["--minutes", "0", "--out", str(tmp_path)])
    assert "--minutes must be > 0" in capsys.readouterr().err
