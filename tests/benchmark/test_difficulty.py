"""``benchmark difficulty``: the steps each planner needs per batch, resumable."""
import json

import pytest

from benchmark.runs import difficulty as dif


@pytest.mark.slow
def test_difficulty_measures_each_planner_and_a_rerun_reuses_the_houses(tmp_path, monkeypatch):
    table = dif.difficulty(tmp_path, [1], houses=1, seed=7, workers=1, progress=False)
    row = table[1]
    assert row["houses"] == 1 and 0.5 < row["terminal_coverage"] < 1.0
    doc = json.loads((tmp_path / "difficulty.json").read_text())
    (house,) = doc["houses"]
    assert house["house"] == "BAT1_SETA_HOUSE1" and house["seed"] == 7
    for name in dif.PLANNERS:
        steps = house[name]["steps"]
        # solved within the budget, or not solved and short of the terminal coverage
        assert (steps is not None and 1 <= steps <= (27 if name == "circ27" else 50)) or \
            house[name]["final_coverage"] < house["terminal_coverage"]
    assert house["grid_coverage"] >= max(house[n]["final_coverage"] for n in dif.PLANNERS) - 0.01
    assert "| 1 | 1 |" in (tmp_path / "difficulty.md").read_text()

    def refuse(*a):
        raise AssertionError("a finished house was measured again")

    monkeypatch.setattr(dif, "house_difficulty", refuse)
    assert dif.difficulty(tmp_path, [1], houses=1, seed=7, workers=1, progress=False) == table


def test_difficulty_refuses_no_houses(tmp_path):
    with pytest.raises(ValueError, match="houses must be >= 1"):
        dif.difficulty(tmp_path, [1], houses=0)
