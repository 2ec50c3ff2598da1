"""``benchmark study``: every candidate trained for a wall time, its snapshots scored on held-out
houses, one JSON per finished candidate (a rerun redoes nothing), the table and the curves."""
import json
from pathlib import Path

import pytest

from benchmark.runs.study import study


@pytest.mark.slow
def test_a_tiny_study_writes_curves_and_resumes(tmp_path):
    # a budget that holds two curve points even when a loaded machine makes the first resets and a PPO
    # update take several seconds
    md = study(out=tmp_path, minutes=0.3, snapshots=2, train_houses=2, test_houses=1, candidates=["ppo_8envs"],
               workers=1, progress=False)
    doc = json.loads((tmp_path / "ppo_8envs.json").read_text())
    curve = doc["curve"]
    assert len(curve) == 2 and curve[0]["wall_s"] < curve[1]["wall_s"] and curve[0]["env_steps"] < curve[1]["env_steps"]
    assert curve[1]["eval"]["episodes"] == 1 and 0 <= curve[1]["eval"]["auc_30"] <= 1
    assert doc["test_houses"][0] not in doc["train_houses"] and doc["cpu"]
    text = md.read_text()
    assert text.count("| ppo_8envs |") == 2
    png = tmp_path / "learning_curves.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    before = (tmp_path / "ppo_8envs.json").stat().st_mtime_ns
    study(out=tmp_path, minutes=0.3, snapshots=2, train_houses=2, test_houses=1, candidates=["ppo_8envs"],
          workers=1, progress=False)
    assert (tmp_path / "ppo_8envs.json").stat().st_mtime_ns == before
    with pytest.raises(ValueError, match="unknown candidate"):
        study(out=tmp_path, candidates=["sac"])


def test_a_benchmark_run_trains_with_the_algorithm_asked_for(tmp_path):
    from benchmark.protocol import Budget, budget
    from benchmark.runs.batches import train_batch
    from scanrl.agents.policy_file import SB3Policy

    with pytest.raises(ValueError, match="unknown training algorithm 'sac'"):
        budget("small", algo="sac")
    b = Budget("tiny", episodes=1, train_eval_houses=1, train_max_steps=3, algo="ppo", prepare=False)
    run = train_batch("geometry", 1, b, str(tmp_path), progress=False)
    assert Path(run["policy"]).parent.name == "geometry_batch01_tiny_ppo"
    assert type(SB3Policy(run["policy"]).model).__name__ == "PPO"
