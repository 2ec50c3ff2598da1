"""The ceiling of a house: its sequences replay to what the file says, and a file made for another
dataset or protocol is refused."""
import dataclasses
import json

import pytest

from benchmark.ceilings import CeilingError, compute_ceilings, house_ceiling, load_ceilings
from benchmark.metrics import coverage_auc, view_efficiency
from benchmark.protocol import Protocol
from scanrl.env import ScanEnv


def _env_dict(cfg):
    return {k: v for k, v in dataclasses.asdict(cfg).items() if v is not None}


def test_a_ceilings_sequences_replay_to_its_figures():
    cfg = dataclasses.replace(Protocol().env_config("geometry", 1), max_steps=20)
    house = "BAT1_SETA_HOUSE3"
    got = house_ceiling(house, _env_dict(cfg), horizon=12, beam=40)
    env = ScanEnv(house=house, config=cfg)
    env.reset(seed=0)
    for a in got["fewest_actions"]:
        *_, terminated, _, _ = env.step(a)
    assert got["fewest"] == len(got["fewest_actions"]) and terminated and env.coverage > got["goal"]
    assert view_efficiency(True, got["fewest"], got["fewest"]) == 1.0
    env.reset(seed=0)
    for a in got["area_actions"]:
        *_, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            break
    assert coverage_auc(env.coverage_curve, 12) == pytest.approx(got["auc_30"])
    assert 0 < got["coverage_5"] <= got["coverage_10"] <= 1


def test_a_ceiling_file_for_another_dataset_or_protocol_is_refused(tmp_path, monkeypatch):
    import benchmark.ceilings as ceilings

    monkeypatch.setattr(ceilings, "house_ceiling", lambda h, env, horizon, beam, data_dir: {
        "house": h, "goal": 0.96, "fewest": 8, "fewest_actions": [0] * 8, "fewest_replayed_coverage": 0.97,
        "replay_misses": 0, "area_actions": [0] * 30, "auc_30": 0.9, "coverage_5": 0.7, "coverage_10": 0.95})
    doc = compute_ceilings("gennbv", tmp_path, workers=1, max_houses=2, progress=False)
    assert len(doc["houses"]) == 2 and (tmp_path / "gennbv.json").exists()
    assert set(load_ceilings("gennbv", tmp_path / "gennbv.json")) == set(doc["houses"])
    for key, value in (("dataset_hash", "0" * 64), ("protocol_version", "0"), ("beam", 7)):
        bad = dict(doc, **{key: value})
        (tmp_path / "bad.json").write_text(json.dumps(bad))
        with pytest.raises(CeilingError, match=f"bad.json: made for {key} .*compute them again"):
            load_ceilings("gennbv", tmp_path / "bad.json")
    with pytest.raises(CeilingError, match="no ceilings for the random track"):
        load_ceilings("random", tmp_path / "none.json")
    # a rerun reads the houses it has back instead of searching again
    monkeypatch.setattr(ceilings, "house_ceiling", lambda *a: pytest.fail("searched again"))
    assert compute_ceilings("gennbv", tmp_path, workers=1, max_houses=2, progress=False) == doc


def test_a_house_on_two_tracks_gets_the_ceiling_of_each_tracks_env(tmp_path, monkeypatch):
    import benchmark.ceilings as ceilings

    monkeypatch.setattr(ceilings, "house_ceiling", lambda h, env, horizon, beam, data_dir: {
        "house": h, "goal": env["terminal_coverage"], "fewest": None, "fewest_actions": [],
        "fewest_replayed_coverage": None, "replay_misses": 0, "area_actions": [], "auc_30": 0.9,
        "coverage_5": 0.5, "coverage_10": 0.8})
    gennbv = compute_ceilings("gennbv", tmp_path, workers=1, progress=False)
    geometry = compute_ceilings("geometry", tmp_path, workers=1, progress=False)
    shared = set(gennbv["houses"]) & set(geometry["houses"])
    assert shared   # batch 12's set A test houses are on both tracks
    assert all(gennbv["houses"][h]["goal"] == 1.0 and geometry["houses"][h]["goal"] == 0.96 for h in shared)
