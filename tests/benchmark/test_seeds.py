"""``benchmark seeds``: seeds at one env-step budget, combined into intervals over seeds and
geometries, the median one shipped; one tiny seed trained, scored and resumed end to end."""
import json

import numpy as np
import pytest

from benchmark.runs.seeds import (
    SeedsError,
    learning_curve,
    load_seeds,
    median_seed,
    over_seeds,
    run_seed,
    seed_dir,
    seeds_table,
    ship_median,
)
from benchmark.scoring.against_ceilings import with_ceilings
from benchmark.scoring.evaluate import policy_digest
from scanrl.agents.policy_file import weights_digest
from tests.benchmark.rows import CEILING, HOUSES, episodes, result_doc


def seed_doc(results, seed, steps_of, budget=1000, dataset="d" * 64, settings=None):
    """A finished seed's file (and a stand-in ONNX beside it) whose episodes solve every house
    in ``steps_of(house)`` steps."""
    eps = episodes(steps_of)
    doc = result_doc(eps)
    scored = with_ceilings(eps, {e["house"]: CEILING for e in eps})
    d = seed_dir(results, "geometry")
    d.mkdir(parents=True, exist_ok=True)
    onnx = d / f"seed_{seed}.onnx"
    onnx.write_bytes(f"policy of seed {seed}".encode())
    body = {"seed": seed, "split": "geometry", "budget_env_steps": budget, "max_houses": 0, "protocol_version": "2",
            "dataset_hash": dataset, "settings": settings or {}, "env_steps": budget, "episodes": 10, "wall_s": 60.0,
            "onnx": onnx.name,
            "onnx_sha256": policy_digest(onnx), "kept": "policy.zip: the only policy the run kept",
            "learning_curve": [{"env_steps": 1000, "episodes": 10, "coverage": 0.9, "solved": 0.5, "steps": 20}],
            "tracks": {"geometry": {"summary": doc["summary"], "stats": doc["stats"], "curve": doc["curve"],
                                    "episodes": scored}},
            "card": {"name": f"seed_{seed}", "file": f"seed_{seed}.onnx", "env_steps": budget, "env": {}}}
    (d / f"seed_{seed}.json").write_text(json.dumps(body))
    return body


def test_the_median_seed_is_shipped_with_every_seed_on_its_card(tmp_path):
    # seed k needs 8 + k steps on every house: view efficiency 8 / (8 + k)
    for k in (3, 0, 4, 1, 2):
        seed_doc(tmp_path, k, lambda h, k=k: 8 + k)
    docs = load_seeds(tmp_path, "geometry")
    assert [d["seed"] for d in docs] == [0, 1, 2, 3, 4]
    assert median_seed(docs, "geometry")["seed"] == 2
    assert median_seed(docs[:4], "geometry")["seed"] == 2   # an even count: the lower middle one
    onnx, card_path = ship_median(tmp_path, "geometry", dest=tmp_path / "policies", weights=tmp_path / "weights")
    assert onnx.read_bytes() == b"policy of seed 2"
    card = json.loads(card_path.read_text())
    assert [s["seed"] for s in card["seeds"]] == [0, 1, 2, 3, 4] and "median of 5 seeds" in card["kept"]
    assert (card["name"], card["file"]) == ("scanrl_geometry", "scanrl_geometry.onnx")
    ves = [s["geometry_view_efficiency"]["value"] for s in card["seeds"]]
    assert ves == pytest.approx([8 / (8 + k) for k in range(5)])
    both = card["over_seeds"]["geometry"]["view_efficiency"]["mean"]
    assert both["value"] == pytest.approx(np.mean([8 / (8 + k) for k in range(5)]))
    assert both["lo"] <= both["value"] <= both["hi"]
    md = seeds_table(tmp_path, "geometry").read_text()
    assert "| 2 (median: what --ship ships) |" in md and "standard deviation" in md
    assert (tmp_path / "seeds_geometry.png").stat().st_size > 0
    # before all five are done, the table claims no more than a median so far
    (seed_dir(tmp_path, "geometry") / "seed_4.json").unlink()
    md = seeds_table(tmp_path, "geometry").read_text()
    assert "(median of those done)" in md and "what --ship ships" not in md


def test_the_median_is_shipped_from_the_weights_folder_or_says_how_to_rebuild_it(tmp_path):
    for k in range(5):
        seed_doc(tmp_path, k, lambda h, k=k: 8 + k)
    weights = tmp_path / "weights" / "geometry"
    weights.mkdir(parents=True)
    for k in range(5):   # the layout of now: no ONNX beside the JSON
        (seed_dir(tmp_path, "geometry") / f"seed_{k}.onnx").rename(weights / f"seed_{k}.onnx")
    onnx, _ = ship_median(tmp_path, "geometry", dest=tmp_path / "policies", weights=tmp_path / "weights")
    assert onnx.read_bytes() == b"policy of seed 2"
    (weights / "seed_2.onnx").write_bytes(b"another policy")
    with pytest.raises(SeedsError, match="seed_2.onnx: not the file seed 2 was scored with"):
        ship_median(tmp_path, "geometry", dest=tmp_path / "policies", weights=tmp_path / "weights")
    (weights / "seed_2.onnx").unlink()
    with pytest.raises(SeedsError, match=r"seed 2's ONNX .* is not here: rebuild it with `benchmark seeds "
                                         r"--split geometry --seeds 2 --env-steps 1000"):
        ship_median(tmp_path, "geometry", dest=tmp_path / "policies", weights=tmp_path / "weights")


def test_the_interval_over_seeds_takes_a_geometry_as_one_unit_of_its_houses_and_seeds(tmp_path):
    # houses of batch 1, geometry 1 are slow under seed 0 only: their unit is the mean of both seeds
    seed_doc(tmp_path, 0, lambda h: 16 if h.startswith("BAT1_") and h.endswith("HOUSE1") else 8)
    seed_doc(tmp_path, 1, lambda h: 8)
    iv = over_seeds(load_seeds(tmp_path, "geometry"), "geometry", "view_efficiency")["mean"]
    units = np.ones(len(HOUSES) // 2)
    units[0] = (0.5 + 1.0) / 2
    assert iv["value"] == pytest.approx(units.mean())
    assert iv["lo"] < iv["value"] <= iv["hi"] == pytest.approx(1.0)


def test_seeds_of_other_budgets_or_too_few_are_refused(tmp_path):
    seed_doc(tmp_path, 0, lambda h: 8)
    seed_doc(tmp_path, 1, lambda h: 9, budget=2000)
    with pytest.raises(SeedsError, match="differ in budget_env_steps"):
        load_seeds(tmp_path, "geometry")
    seed_doc(tmp_path, 1, lambda h: 9, settings={"replay_ratio": 0.25})
    with pytest.raises(SeedsError, match="differ in settings"):
        load_seeds(tmp_path, "geometry")
    with pytest.raises(SeedsError, match="may not set houses, seed"):
        run_seed("geometry", 1, results=tmp_path, settings={"seed": 2, "houses": ["BAT1_SETA_HOUSE1"]})
    seed_doc(tmp_path, 1, lambda h: 9)
    with pytest.raises(SeedsError, match="2 of 5 seeds finished"):
        ship_median(tmp_path, "geometry", dest=tmp_path / "policies", weights=tmp_path / "weights")
    (seed_dir(tmp_path, "geometry") / "seed_1.onnx").write_bytes(b"another file")
    with pytest.raises(SeedsError, match="not the file seed 1 was scored with"):
        ship_median(tmp_path, "geometry", dest=tmp_path / "policies", expect=2, weights=tmp_path / "weights")
    assert not (tmp_path / "policies" / "scanrl_geometry.onnx").exists()


def test_a_variants_table_says_which_settings_it_changed(tmp_path):
    for k in (0, 1):
        seed_doc(tmp_path, k, lambda h, k=k: 8 + k, settings={"replay_ratio": 0.25, "extractor": "nature"})
    md = seeds_table(tmp_path, "geometry").read_text()
    assert "Settings changed from the generalist's: `extractor = \"nature\"`, `replay_ratio = 0.25`." in md
    # against seeds of the generalist's settings that need 10 steps: better on every geometry
    for k in (0, 1):
        seed_doc(tmp_path / "base", k, lambda h: 10)
    md = seeds_table(tmp_path, "geometry", against=tmp_path / "base").read_text()
    row = [line for line in md.splitlines() if line.startswith("| geometry | view_efficiency |")][-1]
    these, those, p = (c.strip() for c in row.strip("|").split("|")[2:])
    assert p == "1.00" and float(these.split()[0]) > float(those.split()[0])
    seed_doc(tmp_path / "base", 0, lambda h: 10, budget=2000)
    with pytest.raises(SeedsError, match="differ in budget_env_steps"):
        seeds_table(tmp_path, "geometry", against=tmp_path / "base")
    seed_doc(tmp_path, 2, lambda h: 8)   # the generalist's own settings: not one result with them
    with pytest.raises(SeedsError, match="differ in settings"):
        seeds_table(tmp_path, "geometry")


def test_the_learning_curve_bins_training_episodes_by_env_steps():
    eps = [{"timesteps": t, "coverage": c, "solved": s, "steps": n}
           for t, c, s, n in ((500, 0.5, 0, 50), (900, 0.7, 1, 30), (1500, 0.9, 1, 10))]
    assert learning_curve(eps, bin_steps=1000) == [
        {"env_steps": 1000, "episodes": 2, "coverage": 0.6, "solved": 0.5, "steps": 40.0},
        {"env_steps": 2000, "episodes": 1, "coverage": 0.9, "solved": 1.0, "steps": 10.0}]


@pytest.mark.slow
def test_a_tiny_seed_is_trained_to_its_steps_scored_and_not_redone(tmp_path, monkeypatch):
    """Trained through the depth sensor, as a variant sets it: its ONNX has no card beside it, so
    its scoring is told the sensor (through the default one it would see what it never saw)."""
    import benchmark.runs.seeds as seeds
    from benchmark.scoring.against_ceilings import score_track

    sensors = []

    def spy(player, track, **kw):
        sensors.append((track, kw.get("sensor")))
        return score_track(player, track, **kw)

    monkeypatch.setattr(seeds, "score_track", spy)
    kw = dict(env_steps=64, out=tmp_path / "runs", results=tmp_path / "results", workers=1, progress=False,
              max_houses=1, houses=("BAT1_SETA_HOUSE3", "BAT7_SETB_HOUSE5"), n_envs=2, processes=1,
              weights=tmp_path / "weights", settings={"env": {"sensor": "depth"}})
    p = run_seed("geometry", 3, **kw)
    assert sensors == [("geometry", "depth"), ("gennbv", "depth")]
    doc = json.loads(p.read_text())
    assert doc["card"]["env"]["sensor"] == "depth"
    assert doc["env_steps"] == 64 and doc["budget_env_steps"] == 64 and doc["seed"] == 3
    assert doc["card"]["config"]["seed"] == 3
    assert set(doc["tracks"]) == {"geometry", "gennbv"}
    geo = doc["tracks"]["geometry"]
    assert len(geo["episodes"]) == 12   # one house a batch: max_houses=1
    for r in geo["episodes"]:
        assert 0.0 <= r["view_efficiency"] <= 1.0 and "normalized_auc_30" in r
    # the weights go outside the results, named in them by both digests and the rebuild command
    onnx = seeds.seed_onnx(tmp_path / "weights", "geometry", 3, {"env": {"sensor": "depth"}})
    assert onnx.parent == tmp_path / "weights" / "geometry" and onnx.name.startswith("seed_3")
    assert not p.with_suffix(".onnx").exists() and policy_digest(onnx) == doc["onnx_sha256"]
    assert doc["weights_sha256"] == weights_digest(onnx) != doc["onnx_sha256"]
    assert doc["rebuild"].startswith("benchmark seeds --split geometry --seeds 3 --env-steps 64 --set env.sensor=")
    stamp = p.stat().st_mtime_ns
    assert run_seed("geometry", 3, **kw) == p and p.stat().st_mtime_ns == stamp
    assert "Quick run: 1 house(s) a group" in seeds_table(tmp_path / "results", "geometry").read_text()


def test_the_gennbv_table_gives_the_shipped_policys_seeds_beside_its_row(tmp_path):
    from benchmark.runs.gennbv import _over_seeds
    from scanrl.agents.policy_card import read_card

    for k in range(5):
        body = seed_doc(tmp_path, k, lambda h, k=k: 8 + k)
        body["tracks"]["gennbv"] = body["tracks"]["geometry"]   # stand-in episodes for the second track
        (seed_dir(tmp_path, "geometry") / f"seed_{k}.json").write_text(json.dumps(body))
    onnx, card_path = ship_median(tmp_path, "geometry", dest=tmp_path / "policies", weights=tmp_path / "weights")
    text = _over_seeds(read_card(onnx))
    card = json.loads(card_path.read_text())
    m = card["over_seeds"]["gennbv"]["normalized_auc_30"]["mean"]
    assert "over its 5 training seeds" in text and f"{m['value']:.1f} [{m['lo']:.1f}, {m['hi']:.1f}]" in text
    assert all(f"seed {k} " in text for k in range(5))
    card_path.unlink()   # a policy without a card of seeds gets no such line
    assert read_card(onnx) is None and _over_seeds({}) == ""


def _as_first_scored(doc):
    """A rescored seed file as it was first written: its first protocol back, no note of rescoring."""
    old = {k: v for k, v in doc.items() if k != "rescored_from"}
    return {**old, "protocol_version": doc["rescored_from"]}


def test_the_committed_seeds_are_what_rescoring_their_episodes_gives(tmp_path):
    # each committed seed was scored under protocol 2 and rescored from the episodes it keeps:
    # doing that again here gives the file back, number for number
    from pathlib import Path

    from benchmark.protocol import PROTOCOL_VERSION
    from benchmark.runs.seeds import rescore_seed

    root = Path(__file__).resolve().parents[2] / "docs" / "results" / "generalist" / "geometry" / "seeds"
    committed = json.loads((root / "seed_2.json").read_text())
    assert committed["protocol_version"] == PROTOCOL_VERSION and committed["rescored_from"] == "2"
    path = tmp_path / "seed_2.json"
    path.write_text(json.dumps(_as_first_scored(committed)))
    assert rescore_seed(path) is True
    assert json.loads(path.read_text()) == committed
    before = path.read_bytes()
    assert rescore_seed(path) is False and path.read_bytes() == before   # already current: untouched


def test_rescoring_against_proven_ceilings_lowers_view_efficiency_only_where_the_beam_was_beaten(tmp_path,
                                                                                              monkeypatch):
    from pathlib import Path

    import benchmark.scoring.against_ceilings as against
    from benchmark.runs.seeds import rescore_seed
    from benchmark.scoring.ceilings import load_ceilings

    root = Path(__file__).resolve().parents[2] / "docs" / "results" / "generalist" / "geometry" / "seeds"
    first = _as_first_scored(json.loads((root / "seed_2.json").read_text()))   # beat the beam once
    exact = {t: load_ceilings(t) for t in first["tracks"]}
    # protocol 2's ceilings: the beam search's fewest steps in the place of the exact search's
    beam = {t: {h: {**r, "fewest": r["beam_fewest"]} for h, r in c.items()} for t, c in exact.items()}
    docs = {}
    for name, ceilings in (("beam", beam), ("exact", exact)):
        monkeypatch.setattr(against, "load_ceilings", lambda t, c=ceilings: c[t])
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(first))
        rescore_seed(path)
        docs[name] = json.loads(path.read_text())["tracks"]["geometry"]
    lowered = {h for h, r in exact["geometry"].items() if r["fewest"] < r["beam_fewest"]}
    assert lowered   # BAT10 house 12 of every set: 6 steps proven against the beam's 7
    pairs = list(zip(docs["beam"]["episodes"], docs["exact"]["episodes"], strict=True))
    changed = {a["house"] for a, b in pairs if a["view_efficiency"] != b["view_efficiency"]}
    assert changed and changed <= lowered
    assert all(b["view_efficiency"] <= a["view_efficiency"] and not b["beats_ceiling"] for a, b in pairs)
    for key in ("normalized_auc_30", "coverage_5", "coverage_10", "steps", "solved"):
        assert [a[key] for a, _ in pairs] == [b[key] for _, b in pairs]
    assert docs["exact"]["summary"]["view_efficiency"] < docs["beam"]["summary"]["view_efficiency"]
    assert docs["beam"]["stats"]["beats_ceiling"] > 0 == docs["exact"]["stats"]["beats_ceiling"]


def test_a_seed_of_an_earlier_protocol_is_rescored_not_trained_again(tmp_path, monkeypatch):
    import benchmark.runs.seeds as seeds_mod
    from benchmark.protocol import PROTOCOL_VERSION
    from benchmark.runs.batches import versions

    dataset = versions("geometry")["dataset_version"]["dataset_hash"]
    seed_doc(tmp_path, 0, lambda h: 9, dataset=dataset)
    import benchmark.scoring.against_ceilings as against

    # ceilings that a later protocol proved shorter: 6 steps where the seed was scored against 8
    monkeypatch.setattr(against, "load_ceilings", lambda t: {h: {**CEILING, "fewest": 6} for h in HOUSES})
    monkeypatch.setattr(seeds_mod, "train", lambda *a, **k: pytest.fail("trained again"))
    path = run_seed("geometry", 0, 1000, out=tmp_path / "runs", results=tmp_path)
    doc = json.loads(path.read_text())
    assert (doc["protocol_version"], doc["rescored_from"]) == (PROTOCOL_VERSION, "2")
    ves = [e["view_efficiency"] for e in doc["tracks"]["geometry"]["episodes"]]
    assert ves == pytest.approx([6 / 9] * len(HOUSES))
    assert doc["tracks"]["geometry"]["summary"]["view_efficiency"] == pytest.approx(6 / 9)


def test_shipping_the_same_median_again_keeps_its_cards_batch_scores(tmp_path):
    for k in range(5):
        seed_doc(tmp_path, k, lambda h, k=k: 8 + k)
    kw = {"dest": tmp_path / "policies", "weights": tmp_path / "weights"}
    _, card_path = ship_median(tmp_path, "geometry", **kw)
    card = json.loads(card_path.read_text())
    card["scores"] = {"batch_01": {"test/scanrl": {"solved_ratio": 1.0}}}
    card_path.write_text(json.dumps(card))
    ship_median(tmp_path, "geometry", **kw)
    again = json.loads(card_path.read_text())
    assert again["scores"] == card["scores"] and again["protocol_version"] == "2"   # the same file: its scores stand
    for k in range(5):   # another median: seed 1 now (seed k needs 8 + (k + 1) % 5 steps)
        seed_doc(tmp_path, k, lambda h, k=k: 8 + (k + 1) % 5)
    onnx, _ = ship_median(tmp_path, "geometry", **kw)
    assert onnx.read_bytes() == b"policy of seed 1" and json.loads(card_path.read_text())["scores"] == {}

