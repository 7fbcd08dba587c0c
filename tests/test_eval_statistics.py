"""clipft.eval.statistics: the success figures of the records, and the Wilson interval."""

import json

import pytest

from clipft.eval.config import EvalConfig
from clipft.eval.statistics import mean_measured, summarise, wilson_interval
from clipft.scorers import ScorerConfig
from clipft.tasks import REARRANGE_TASKS

BOX = REARRANGE_TASKS["box-rearrangement"]


def test_wilson_interval_known_values():
    assert wilson_interval(0, 30) == pytest.approx((0.0, 0.11351), abs=1e-5)  # z^2 / (n + z^2)
    assert wilson_interval(30, 30) == pytest.approx((0.88649, 1.0), abs=1e-5)
    assert wilson_interval(15, 30) == pytest.approx((0.33154, 0.66846), abs=1e-5)  # centre 0.5, half 0.16846
    with pytest.raises(ValueError, match="trials"):
        wilson_interval(0, 0)


def record(trial, first, final=None, probe=None):
    row = {
        "task": BOX.name,
        "scorer": "Goal",
        "trial": trial,
        "steps": 40,
        "success_any": first is not None,
        "success_final": final,
        "metaworld_success_any": False,
        "metaworld_success_final": None,
        "first_success_step": first,
    }
    if probe is not None:
        row["probe_signal"] = probe
    return row


def test_rates_skip_unmeasured_last_steps_and_sets_and_agreement_are_summed(tmp_path):
    assert mean_measured([None, True, False]) == 0.5 and mean_measured([None]) is None
    path = tmp_path / "episodes.jsonl"
    bins = [[1, 2], [0, 0], [3, 3], [0, 1], [0, 0]]
    rows = [record(0, 5, True, bins), record(1, None, False, bins), record(30, 20), record(31, 11)]
    path.write_text("".join(json.dumps(row) + "\n" for row in rows))
    cfg = EvalConfig(tasks=BOX.name, scorers=[ScorerConfig(), ScorerConfig(name="No signal", kind="none")])
    results = summarise(cfg, [BOX], path)
    assert results["scorers"] == ["Goal", "No signal"] and results["tasks"] == [BOX.name]
    entry = results["success"][BOX.name]["Goal"]
    assert list(results["success"][BOX.name]) == ["Goal"]  # a column without records has no entry
    assert (entry["trials"], entry["success_any"], entry["success_final"]) == (4, 0.75, 0.5)
    assert entry["metaworld_success_final"] is None  # not measured in any trial
    assert entry["success_any_ci95"] == list(wilson_interval(3, 4))
    assert entry["first_success_median"] == 11.0
    assert entry["success_first_quarter"] == 0.25  # steps 5 <= 40 / 4, not 11 or 20
    assert entry["success_any_by_set"] == {"0": 0.5, "1": 1.0}  # trials 30, 31: the protocol at seed 1
    assert (entry["probe_signal_agreement"], entry["probe_moves"]) == (8 / 12, 12)
    assert entry["probe_signal_by_distance"]["< 5 cm"] == [0.5, 4]
    assert entry["probe_signal_by_distance"]["5-10 cm"] == [None, 0]
    assert "gradient_signal_agreement" not in entry  # no gradient moves recorded
