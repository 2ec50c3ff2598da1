"""``benchmark generalist``: one policy over every batch's train houses, shipped as ONNX with a
card that names the split's dataset, scored per batch, resumable stage by stage; and the shipped
policies themselves."""
import json
from pathlib import Path

import numpy as np
import pytest

from benchmark.protocol import Protocol
from benchmark.runs.generalist import generalist, generalist_config, rescore, train_houses
from benchmark.scoring.evaluate import policy_digest
from benchmark.splits import load_split, split_info
from houses3k.model.ids import parse_house_id

POLICIES = Path(__file__).resolve().parents[2] / "assets" / "policies"


def test_the_generalist_trains_on_every_batch_with_each_batchs_terminal():
    houses = train_houses("geometry")
    assert len(houses) == 12 * 225 and len(set(houses)) == len(houses)
    assert set(houses) == {h for b in range(1, 13) for h in load_split("geometry", b).train}
    assert [parse_house_id(h).batch for h in houses[:12]] == list(range(1, 13))   # any prefix spans the batches
    cfg = generalist_config("geometry")
    cfg.validate()
    p = Protocol()
    for b in range(1, 13):
        assert cfg.env.terminal_for(f"BAT{b}_SETA_HOUSE1") == p.terminal("geometry", b)
    assert generalist_config("random").env.terminal_for("BAT7_SETA_HOUSE1") == p.terminal("random", 7) == 0.96


@pytest.mark.slow
def test_a_tiny_generalist_is_shipped_scored_and_resumed(tmp_path):
    import onnxruntime as ort

    houses = ("BAT1_SETA_HOUSE3", "BAT7_SETB_HOUSE5")
    kw = dict(split="geometry", minutes=0.2, out=tmp_path / "runs", dest=tmp_path / "policies",
              results=tmp_path / "results", batches=[1], workers=1, progress=False, train_eval_houses=1,
              test_eval_houses=1, houses=houses, n_envs=2, processes=1)
    md = generalist(**kw)
    onnx, card_path = tmp_path / "policies" / "scanrl_geometry.onnx", tmp_path / "policies" / "scanrl_geometry.json"
    card = json.loads(card_path.read_text())
    assert card["dataset_hash"] == split_info("geometry")["dataset_version"]["dataset_hash"]
    assert card["env_steps"] > 0 and 0.2 * 60 <= card["wall_s"] < 0.2 * 60 + 30 and card["machine"]["cpu"]
    assert card["trained_on"]["houses"] == 2 and set(card["scores"]) == {"batch_01"}
    assert card["kept"].split(":")[0] in ("best.zip", "policy.zip")
    assert card["scores"]["batch_01"]["test/scanrl"]["episodes"] == 1
    sess = ort.InferenceSession(str(onnx), providers=["CPUExecutionProvider"])
    out = sess.run(None, {sess.get_inputs()[0].name: np.zeros((3, 6, 84, 84), np.uint8)})[0]
    assert out.shape[0] == 3
    # scanrl eval takes the shipped file as it is: the env comes from its card
    from scanrl.agents.policy_file import load_policy
    from scanrl.cli import _eval_env, build_parser

    env = _eval_env(build_parser().parse_args(["eval", str(onnx), "--house", "BAT7_SETB_HOUSE5"]), load_policy(onnx))
    assert env.cfg.elevation_levels_deg == (10.0, 45.0, 80.0) and env.cfg.terminal_for("BAT7_SETB_HOUSE5") == 0.87
    doc = json.loads((tmp_path / "results" / "geometry" / "batch_01.json").read_text())
    assert doc["policy_sha256"] == card["sha256"] and doc["budget"] == "generalist"
    # the GenNBV protocol says which of its houses the policy trained on
    from benchmark.runs.gennbv import run_gennbv

    gennbv = run_gennbv(out=tmp_path / "gennbv", policy=str(onnx), houses=1, workers=1, progress=False).read_text()
    assert "0 of these 1 houses are among them" in gennbv and "On the other 1 alone (BAT12_SETA_HOUSE1)" in gennbv
    assert "| 1 |" in md.read_text() and (tmp_path / "results" / "table3_generalist_geometry.png").stat().st_size
    # a rerun: the run's time is spent, the policy already shipped, the batch already scored
    stamps = {p: p.stat().st_mtime_ns for p in (onnx, tmp_path / "results" / "geometry" / "batch_01.json")}
    generalist(**kw)
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    # scored again without training: a batch scored on today's dataset stays, the card says which
    rescore("geometry", dest=kw["dest"], results=kw["results"], batches=[1], workers=1, progress=False,
            train_eval_houses=1, test_eval_houses=1)
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    assert json.loads(card_path.read_text())["scores_dataset_hash"] == card["dataset_hash"]
    with pytest.raises(FileNotFoundError, match="no shipped geometry policy"):
        rescore("geometry", dest=tmp_path / "nothing", results=kw["results"], progress=False)


@pytest.mark.parametrize("split", ["geometry"])
def test_the_shipped_policy_loads_and_its_card_names_the_split_dataset(split):
    from benchmark.tracks import track_episodes
    from scanrl.agents.policy_file import check_compatible, load_policy
    from scanrl.env import ScanEnv

    onnx, card = POLICIES / f"scanrl_{split}.onnx", json.loads((POLICIES / f"scanrl_{split}.json").read_text())
    today = split_info(split)["dataset_version"]["dataset_hash"]
    assert card["dataset_hash"] == today and card.get("scores_dataset_hash", today) == today
    assert card["file"] == onnx.name and card["sha256"] == policy_digest(onnx) and card["algorithm"] in ("dqn", "ppo")
    policy = load_policy(onnx)
    env = ScanEnv(house="BAT1_SETA_HOUSE3", config=track_episodes(split)[0].env)
    check_compatible(policy, env)
    obs = np.random.default_rng(0).integers(0, 256, (5, 6, 84, 84), dtype=np.uint8)
    actions = policy.act(obs)
    assert actions.shape == (5,) and set(np.asarray(actions).tolist()) <= set(range(6))
    assert len(card["scores"]) == 12 and all(s["test/scanrl"]["episodes"] == 25 for s in card["scores"].values())


def test_the_committed_table_3_is_what_its_batches_give_against_the_shipped_ceilings(tmp_path):
    # `benchmark generalist --table` scores nothing: the table comes from the batches' episodes
    import shutil

    from benchmark.protocol import PROTOCOL_VERSION
    from benchmark.runs.generalist import shipped_table

    root = Path(__file__).resolve().parents[2]
    shutil.copytree(root / "docs" / "results" / "generalist" / "geometry", tmp_path / "geometry",
                    ignore=shutil.ignore_patterns("seeds"))
    md = shipped_table("geometry", dest=root / "assets" / "policies", results=tmp_path)
    committed = root / "docs" / "results" / "generalist" / "table3_generalist_geometry.md"
    assert md.read_text() == committed.read_text()
    assert f"## Under protocol {PROTOCOL_VERSION}" in md.read_text()
    with pytest.raises(FileNotFoundError, match="no shipped geometry policy"):
        shipped_table("geometry", dest=tmp_path / "none", results=tmp_path)
