"""The ceiling of a house: its sequences replay to what the file says, and a file made for another
dataset or protocol is refused."""
import dataclasses
import json

import pytest

from benchmark.protocol import Protocol
from benchmark.scoring.ceilings import CeilingError, compute_ceilings, house_ceiling, house_exact, load_ceilings
from benchmark.scoring.metrics import coverage_auc, view_efficiency
from scanrl.env import ScanEnv


def _env_dict(cfg):
    return {k: v for k, v in dataclasses.asdict(cfg).items() if v is not None}


def _fake_exact(fewest=7):
    """A stand-in for the exact search: a proven ``fewest`` where the house's goal is below 1."""
    from scanrl.bounds.exact import SEARCH_VERSION

    def exact(h, env, data_dir):
        goal = env["terminal_coverage"]
        return {"house": h, "goal": goal, "search_version": SEARCH_VERSION, "reachable_share": 1.0,
                "fewest": fewest if goal < 1 else None, "fewest_lower": fewest if goal < 1 else None,
                "fewest_proven": goal < 1, "path_free_bound": 3, "walk_excess": [0.0], "max_excess": 0.0}
    return exact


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
    import benchmark.scoring.ceilings as ceilings

    monkeypatch.setattr(ceilings, "house_ceiling", lambda h, env, horizon, beam, data_dir, random_seed: {
        "house": h, "goal": env["terminal_coverage"], "fewest": 8, "fewest_actions": [0] * 8,
        "fewest_replayed_coverage": 0.97, "replay_misses": 0, "area_actions": [0] * 30, "auc_30": 0.9,
        "coverage_5": 0.7, "coverage_10": 0.95, "random_seed": random_seed, "random_auc_30": 0.5})
    monkeypatch.setattr(ceilings, "house_exact", _fake_exact())
    doc = compute_ceilings("gennbv", tmp_path, workers=1, max_houses=2, progress=False)
    assert len(doc["houses"]) == 2 and (tmp_path / "gennbv.json").exists()
    assert set(load_ceilings("gennbv", tmp_path / "gennbv.json")) == set(doc["houses"])
    for key, value in (("dataset_hash", "0" * 64), ("protocol_version", "0"), ("beam", 7), ("search_version", 0)):
        bad = dict(doc, **{key: value})
        (tmp_path / "bad.json").write_text(json.dumps(bad))
        with pytest.raises(CeilingError, match=f"bad.json: made for {key} .*compute them again"):
            load_ceilings("gennbv", tmp_path / "bad.json")
    with pytest.raises(CeilingError, match="no ceilings for the random track"):
        load_ceilings("random", tmp_path / "none.json")
    # a rerun reads the houses it has back instead of searching again
    monkeypatch.setattr(ceilings, "house_ceiling", lambda *a: pytest.fail("searched again"))
    monkeypatch.setattr(ceilings, "house_exact", lambda *a: pytest.fail("searched again"))
    assert compute_ceilings("gennbv", tmp_path, workers=1, max_houses=2, progress=False) == doc


def test_a_house_on_two_tracks_gets_the_ceiling_of_each_tracks_env(tmp_path, monkeypatch):
    import benchmark.scoring.ceilings as ceilings

    monkeypatch.setattr(ceilings, "house_ceiling", lambda h, env, horizon, beam, data_dir, random_seed: {
        "house": h, "goal": env["terminal_coverage"], "fewest": None, "fewest_actions": [],
        "fewest_replayed_coverage": None, "replay_misses": 0, "area_actions": [], "auc_30": 0.9,
        "coverage_5": 0.5, "coverage_10": 0.8, "random_seed": random_seed, "random_auc_30": 0.5})
    monkeypatch.setattr(ceilings, "house_exact", _fake_exact())
    gennbv = compute_ceilings("gennbv", tmp_path, workers=1, progress=False)
    geometry = compute_ceilings("geometry", tmp_path, workers=1, progress=False)
    shared = set(gennbv["houses"]) & set(geometry["houses"])
    assert shared   # batch 12's set A test houses are on both tracks
    assert all(gennbv["houses"][h]["goal"] == 1.0 and geometry["houses"][h]["goal"] == 0.96 for h in shared)


def test_normalized_auc_is_0_for_the_random_policy_and_100_for_the_ceilings_sequence(tmp_path, monkeypatch):
    from benchmark.scoring.evaluate import evaluate_player
    from benchmark.scoring.metrics import normalized_auc

    cfg = dataclasses.replace(Protocol().env_config("gennbv", 12), max_steps=12)
    house = "BAT12_SETA_HOUSE1"
    got = house_ceiling(house, _env_dict(cfg), horizon=12, beam=20, random_seed=3)
    # the random baseline as a track scores it: the house first in its group, evaluation seed 3
    row = evaluate_player("random", [house], cfg, Protocol(horizon=12, eval_seed=3), workers=1, progress=False)[0]
    assert normalized_auc(row["auc_30"], got["random_auc_30"], got["auc_30"]) == pytest.approx(0.0, abs=1e-9)
    env = ScanEnv(house=house, config=cfg)
    env.reset(seed=0)
    for a in got["area_actions"]:
        env.step(a)
    replayed = coverage_auc(env.coverage_curve, 12)
    assert normalized_auc(replayed, got["random_auc_30"], got["auc_30"]) == pytest.approx(100.0)
    # a cached search from before the random policy was part of a ceiling gets only that part added
    import benchmark.scoring.ceilings as ceilings

    monkeypatch.setattr(ceilings, "house_ceiling", lambda h, env, horizon, beam, data_dir, random_seed: {
        "house": h, "goal": env["terminal_coverage"], "fewest": None, "fewest_actions": [],
        "fewest_replayed_coverage": None,
        "replay_misses": 0, "area_actions": [0] * 30, "auc_30": 0.9, "coverage_5": 0.7, "coverage_10": 0.95})
    monkeypatch.setattr(ceilings, "house_exact", _fake_exact())
    old = compute_ceilings("gennbv", tmp_path, workers=1, max_houses=2, progress=False)
    assert all("random_auc_30" not in r for r in old["houses"].values())
    monkeypatch.setattr(ceilings, "house_ceiling", lambda *a: pytest.fail("searched again"))
    monkeypatch.setattr(ceilings, "random_auc", lambda h, env, horizon, data_dir, seed: {
        "house": h, "random_seed": seed, "random_auc_30": 0.25 + seed})
    now = compute_ceilings("gennbv", tmp_path, workers=1, max_houses=2, progress=False)
    assert [r["random_auc_30"] for r in now["houses"].values()] == [0.25, 1.25]   # seeds 0 and 1, in track order
    assert all(now["houses"][h]["auc_30"] == old["houses"][h]["auc_30"] for h in old["houses"])


def test_the_hidden_tracks_ceilings_are_the_operators_and_name_their_seed(tmp_path, monkeypatch):
    import benchmark.scoring.ceilings as ceilings

    monkeypatch.setattr(ceilings, "house_ceiling", lambda h, env, horizon, beam, data_dir, random_seed: {
        "house": h, "goal": env["terminal_coverage"], "fewest": 7, "fewest_actions": [0] * 7,
        "fewest_replayed_coverage": 0.97, "replay_misses": 0, "area_actions": [], "auc_30": 0.9,
        "coverage_5": 0.5, "coverage_10": 0.8, "random_seed": random_seed, "random_auc_30": 0.5})
    monkeypatch.setattr(ceilings, "house_exact", _fake_exact())
    monkeypatch.setenv("HOUSES3K_HIDDEN_SEED", "12345")
    monkeypatch.setenv("HOUSES3K_HIDDEN_CEILINGS", str(tmp_path / "op" / "hidden.json"))
    with pytest.raises(CeilingError, match=r"op/hidden.json: no ceilings for the hidden track .*--out"):
        load_ceilings("hidden")
    doc = compute_ceilings("hidden", tmp_path / "op", workers=1, max_houses=1, progress=False)
    assert len(doc["houses"]) == 12 and "12345" not in json.dumps(doc)   # the seed's digest, not the seed
    assert set(load_ceilings("hidden")) == set(doc["houses"])   # read from the operator's path
    monkeypatch.setenv("HOUSES3K_HIDDEN_SEED", "999")
    with pytest.raises(CeilingError, match="made for hidden_seed_digest"):
        load_ceilings("hidden")


def test_a_tracks_ceiling_holds_both_searches_and_is_summarised_and_resumed(tmp_path, monkeypatch, capsys):
    import benchmark.scoring.ceilings as ceilings
    from benchmark.cli import main

    assert main(["ceiling", "--track", "gennbv", "--max-houses", "1", "--out", str(tmp_path), "--workers", "1"]) == 0
    doc = json.loads((tmp_path / "gennbv.json").read_text())
    (rec,) = doc["houses"].values()
    # the gennbv track never stops early: no fewest, but the views the reachable surface needs,
    # beside the beam search's running area
    assert rec["fewest"] is None and rec["path_free_bound"] >= 2 and 0.9 < rec["reachable_share"] <= 1.0
    assert rec["beam_fewest"] is None and 0 < rec["random_auc_30"] < rec["auc_30"] <= 1
    assert doc["summary"]["houses"] == 1 and doc["search"] == "exact" and "1 houses" in capsys.readouterr().out

    def boom(*_a, **_k):
        raise AssertionError("a finished house is not searched again")

    monkeypatch.setattr(ceilings, "house_exact", boom)
    monkeypatch.setattr(ceilings, "house_ceiling", boom)
    again = ceilings.compute_ceilings("gennbv", tmp_path, workers=1, max_houses=1, progress=False)
    assert again["houses"] == doc["houses"]


def test_a_ceiling_record_takes_fewest_from_the_exact_search_and_keeps_the_beams_beside():
    from benchmark.scoring.ceilings import ceiling_record

    beam = {"house": "H", "goal": 0.96, "fewest": 8, "fewest_actions": [0] * 8, "fewest_replayed_coverage": 0.97,
            "replay_misses": 1, "auc_30": 0.9, "random_auc_30": 0.5}
    exact = {"house": "H", "goal": 0.96, "fewest": 7, "fewest_proven": True, "path_free_bound": 4}
    rec = ceiling_record(beam, exact)
    assert (rec["fewest"], rec["beam_fewest"], rec["beam_replay_misses"], rec["auc_30"]) == (7, 8, 1, 0.9)
    assert "fewest_actions" not in rec and rec["beam_fewest_actions"] == [0] * 8
    with pytest.raises(ValueError, match="different houses or goals"):
        ceiling_record(beam, {**exact, "goal": 0.87})


@pytest.mark.slow
def test_an_exact_ceiling_record_replays_and_is_no_longer_than_the_beams():
    cfg = Protocol().env_config("geometry", 10)
    house = "BAT10_SETA_HOUSE12"
    rec = house_exact(house, _env_dict(cfg))
    assert rec["fewest_proven"] and rec["fewest"] == rec["fewest_lower"] == len(rec["fewest_actions"])
    assert rec["path_free_bound"] <= rec["fewest"] + 1 and rec["margin_held"]
    beam = house_ceiling(house, _env_dict(cfg), horizon=5, beam=300)
    assert rec["fewest"] < beam["fewest"]       # 6 against 7 (see tests/scanrl/test_reachable_and_exact.py)
    env = ScanEnv(house=house, config=cfg)
    env.reset(seed=0)
    for a in rec["fewest_actions"]:
        *_, terminated, _, _ = env.step(a)
    assert terminated and env.coverage == rec["fewest_replayed_coverage"]


def test_no_episode_of_the_shipped_generalist_beats_a_proven_ceiling():
    # the beam search's ceiling was beaten on the BAT10 house 12 geometry (6 steps against 7);
    # a proven ceiling is the fewest steps, so no recorded episode may take fewer
    from pathlib import Path

    exact = load_ceilings("geometry")
    results = Path(__file__).resolve().parents[2] / "docs" / "results" / "generalist" / "geometry"
    episodes = [ep for f in sorted((results / "seeds").glob("seed_*.json"))
                for ep in json.loads(f.read_text())["tracks"]["geometry"]["episodes"]]
    episodes += [ep for f in sorted(results.glob("batch_*.json"))
                 for ep in json.loads(f.read_text())["results"]["test/scanrl"]["episodes"]]
    checked = 0
    for ep in episodes:
        r = exact[ep["house"]]
        if ep["solved"] and r["fewest_proven"]:
            assert ep["steps"] >= r["fewest"], ep["house"]
            checked += 1
    assert checked > 0.9 * len(episodes) > 1500
    # and the houses the beam's ceiling was beaten on are among those it lowered
    assert exact["BAT10_SETA_HOUSE12"]["fewest"] == 6 and exact["BAT10_SETA_HOUSE12"]["fewest_proven"]


def test_the_ceilings_proof_status_counts_proven_bounded_and_unreached_houses(tmp_path):
    from benchmark.scoring.ceilings import _key, ceiling_status

    def rec(fewest, lower, proven, share, goal=0.96):
        return {"goal": goal, "fewest": fewest, "fewest_lower": lower, "fewest_proven": proven,
                "reachable_share": share}

    houses = {"A": rec(7, 7, True, 1.0), "B": rec(9, 7, False, 0.995), "C": rec(8, 6, False, 1.0),
              "D": rec(None, 12, False, 0.9)}
    path = tmp_path / "geometry.json"
    path.write_text(json.dumps({**_key("geometry", 300), "houses": houses}))
    text = ceiling_status("geometry", path)
    assert "proven by the exact search on 1 of 4" in text and "2 left between proven bounds (6-9 steps)" in text
    assert "1 with no sequence" in text and "at least 90.00%" in text
    path.write_text(json.dumps({**_key("gennbv", 300), "houses": {"A": rec(None, None, False, 0.98, goal=1.0)}}))
    assert "never reached by design" in ceiling_status("gennbv", path)
    assert ceiling_status("random", tmp_path / "none.json").startswith("Ceilings not available here:")
    # the shipped tracks: every house proven
    assert "on 300 of 300;" in ceiling_status("geometry") and "on 300 of 300;" in ceiling_status("random")
