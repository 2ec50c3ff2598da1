"""Benchmark: splits without leaks, metrics against hand-computed values, validated
submissions, and a leaderboard that never loses or overwrites a row."""
import json
import os
import re
import shutil
import sqlite3
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from benchmark.scoring import metrics
from benchmark.splits import (
    BATCH6_GEOMETRY_TEST,
    DATASET_VERSION,
    KINDS,
    load_split,
    make_split,
    split_info,
)
from houses3k.model.ids import parse_house_id


@pytest.mark.parametrize("kind", ["random", "geometry"])
def test_splits_are_90_10_and_the_shipped_files_are_reproducible(kind):
    for b in range(1, 13):
        sp = load_split(kind, b)
        assert sp == make_split(kind, b)
        assert len(sp.train) == 225 and len(sp.test) == 25
        assert not set(sp.train) & set(sp.test)
        ids = [parse_house_id(h) for h in sp.train + sp.test]
        assert {h.batch for h in ids} == {b} and len(set(ids)) == 250
        per_set = {}
        for h in map(parse_house_id, sp.test):
            per_set.setdefault(h.set, set()).add(h.number)
        assert sorted(per_set) == list("ABCDE") and all(len(v) == 5 for v in per_set.values())


def test_the_shipped_split_files_are_what_write_split_files_writes(tmp_path):
    from benchmark.splits import SPLIT_DIR, write_split_files

    written = write_split_files(tmp_path)
    assert sorted(p.name for p in written) == sorted(p.name for p in SPLIT_DIR.glob("*.json"))
    for p in written:
        assert p.read_bytes() == (SPLIT_DIR / p.name).read_bytes(), p.name


def test_geometry_split_has_no_geometry_leak_and_random_split_does():
    leaks = 0
    for b in range(1, 13):
        g = load_split("geometry", b)
        assert not g.geometries("train") & g.geometries("test"), f"batch {b} leaks geometry"
        r = load_split("random", b)
        leaks += len(r.geometries("train") & r.geometries("test"))
    assert leaks > 0   # the random split is the one that shares geometries, by design
    b6 = {parse_house_id(h).number for h in load_split("geometry", 6).test}
    assert b6 == set(BATCH6_GEOMETRY_TEST)


def test_gennbv_split_and_versions():
    sp = load_split("gennbv", 0)
    assert load_split("gennbv") == sp   # one batch: it need not be named
    assert sp.test == tuple(f"BAT12_SETA_HOUSE{n}" for n in range(1, 51))
    assert len(sp.train) == 5 * 50 + 6 and "BAT11_SETA_HOUSE6" in sp.train and "BAT11_SETA_HOUSE7" not in sp.train
    for kind in KINDS:
        info = split_info(kind)
        assert info["split_version"] == "v1"
        assert set(info["dataset_version"]) == {"generator_version", "seed", "dataset_hash", "libraries"}
        assert re.fullmatch("[0-9a-f]{64}", info["dataset_version"]["dataset_hash"])
        assert info["dataset_version"] == DATASET_VERSION   # the files name the published dataset


def test_a_broken_split_file_is_named(tmp_path):
    from benchmark.splits import SplitError

    p = tmp_path / "geometry-v1.json"
    p.write_text('{"batches": {"1": {"train": ["BAT1_SETA_HOUSE99"], "test": []}}}')
    with pytest.raises(SplitError, match="geometry-v1.json: batch 1: house number must be 1..50"):
        load_split("geometry", 1, path=p)
    with pytest.raises(SplitError, match="no batch 2"):
        load_split("geometry", 2, path=p)
    with pytest.raises(SplitError, match=r"geometry-v1.json: the geometry split has 12 batches .*name one, "
                                         r"load_split\('geometry', batch\)"):
        load_split("geometry")


def test_metrics_by_hand():
    cov = [0.1, 0.5, 0.7]   # after the first view, then after actions 1 and 2; solved at 2
    assert metrics.padded_curve(cov, 4).tolist() == [0.5, 0.7, 0.7, 0.7]
    assert metrics.coverage_auc(cov, 4) == pytest.approx(0.65)
    assert metrics.final_coverage(cov, 4) == 0.7
    assert metrics.coverage_auc([0.0, 0.2, 0.4, 0.6, 0.8], 2) == pytest.approx(0.3)
    ch, acc, comp = metrics.chamfer(np.array([[0.0, 0, 0]]), np.array([[0.0, 0, 0], [2.0, 0, 0]]))
    assert (acc, comp, ch) == (0.0, 1.0, 0.5)
    ch, acc, comp = metrics.chamfer(np.array([[0.0, 0, 1], [3.0, 0, 0]]), np.array([[0.0, 0, 0]]))
    assert acc == pytest.approx(2.0) and comp == pytest.approx(1.0) and ch == pytest.approx(1.5)
    assert metrics.chamfer(np.zeros((0, 3)), np.zeros((1, 3)))[0] == float("inf")

    from scanrl.baselines import EpisodeResult

    r = EpisodeResult("p", "BAT1_SETA_HOUSE1", 2, 50.0, cov, True, [], [])
    s = metrics.score_episode(r, np.array([[0.0, 0, 1]]), np.array([[0.0, 0, 0]]), scale=20.0, horizon=4)
    assert s.chamfer == pytest.approx(1.0) and s.chamfer_m == pytest.approx(0.05) and s.auc_30 == pytest.approx(0.65)


def test_protocol_terminal_coverages():
    from benchmark.protocol import Protocol

    p = Protocol()
    assert [p.terminal("random", b) for b in (1, 7, 8, 10)] == [0.96, 0.96, 0.87, 0.87]
    assert [p.terminal("geometry", b) for b in (1, 7, 8, 10)] == [0.96, 0.87, 0.87, 0.87]
    g = p.env_config("gennbv", 12)
    assert g.max_steps == 30 and g.terminal_coverage == 1.0


# ----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def good_onnx(tmp_path_factory):
    """An exported (untrained) DQN policy."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from scanrl.agents.onnx_export import export_onnx
    from scanrl.agents.runconfig import TrainConfig
    from scanrl.agents.train import build_model, make_env

    d = tmp_path_factory.mktemp("policy")
    cfg = TrainConfig(house="BAT1_SETA_HOUSE3", n_envs=1)
    build_model(cfg, DummyVecEnv([lambda: make_env(cfg)])).save(d / "p.zip")
    export_onnx(d / "p.zip", d / "good.onnx")
    return d / "good.onnx"


def _custom_op(path):
    import onnx
    from onnx import TensorProto, helper

    x = helper.make_tensor_value_info("obs", TensorProto.UINT8, ["N", 6, 84, 84])
    y = helper.make_tensor_value_info("action", TensorProto.INT64, ["N"])
    node = helper.make_node("MagicPlanner", ["obs"], ["action"], domain="com.example")
    m = helper.make_model(helper.make_graph([node], "g", [x], [y]),
                          opset_imports=[helper.make_opsetid("", 17), helper.make_opsetid("com.example", 1)])
    onnx.save(m, path)


def _wrong_shape(path):
    import onnx
    from onnx import TensorProto, helper

    x = helper.make_tensor_value_info("obs", TensorProto.UINT8, ["N", 3, 64, 64])
    y = helper.make_tensor_value_info("action", TensorProto.INT64, ["N"])
    nodes = [helper.make_node("Cast", ["obs"], ["f"], to=TensorProto.FLOAT),
             helper.make_node("ReduceMean", ["f"], ["m"], axes=[1, 2, 3], keepdims=0),
             helper.make_node("Cast", ["m"], ["action"], to=TensorProto.INT64)]
    graph = helper.make_graph(nodes, "g", [x], [y])
    onnx.save(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)]), path)


def test_bad_submissions_are_rejected_with_clear_messages_and_leave_no_row(tmp_path, good_onnx):
    from benchmark.leaderboard.db import rows
    from benchmark.leaderboard.scoring import submit
    from benchmark.leaderboard.submission import SubmissionError, validate

    db = tmp_path / "lb.sqlite"
    trunc = tmp_path / "truncated.onnx"
    trunc.write_bytes(good_onnx.read_bytes()[: good_onnx.stat().st_size // 3])
    custom = tmp_path / "custom.onnx"
    _custom_op(custom)
    wrong = tmp_path / "wrong.onnx"
    _wrong_shape(wrong)
    cases = [
        (trunc, {}, r"truncated.onnx: not an ONNX model \(truncated or corrupt"),
        (custom, {}, r"custom.onnx: .*(non-standard operator set 'com.example'|custom operator)"),
        (wrong, {}, r"wrong.onnx: input must be uint8 \(N, 6, 84, 84\), found \(N, 3, 64, 64\)"),
        (good_onnx, {"max_bytes": 1000}, r"good.onnx: file is .* over the 0 MiB limit"),
        (tmp_path / "missing.onnx", {}, "no such file"),
    ]
    for path, kw, msg in cases:
        with pytest.raises(SubmissionError, match=msg):
            validate(path, **kw)
    for path in (trunc, custom, wrong):
        with pytest.raises(SubmissionError):
            submit(db, path, "bad", "gennbv")
    assert rows(db) == []


def test_submission_lands_once_and_rows_are_never_overwritten(tmp_path, good_onnx):
    from benchmark.leaderboard.db import LeaderboardError, connect, rows
    from benchmark.leaderboard.scoring import Limits, submit

    db = tmp_path / "lb.sqlite"
    limits = Limits(wall_s=300, max_houses=1)
    rid = submit(db, good_onnx, "untrained dqn", "gennbv", limits, workers=1)
    (row,) = rows(db)
    assert row["id"] == rid and row["episodes"] == 1 and row["track"] == "gennbv"
    curve = json.loads(row["curve"])  # one episode: the mean curve is its curve
    assert len(curve) == 31 and row["auc_30"] == pytest.approx(np.mean(curve[1:]))
    assert row["final_coverage_30"] == pytest.approx(curve[-1])
    assert row["dataset_hash"] and row["split_version"] == "v1" and len(row["sha256"]) == 64
    with pytest.raises(LeaderboardError, match=f"already on the gennbv track as row {rid}"):
        submit(db, good_onnx, "same file again", "gennbv", limits)
    copy = tmp_path / "renamed.onnx"
    shutil.copy(good_onnx, copy)
    with pytest.raises(LeaderboardError, match="identical file"):
        submit(db, copy, "renamed copy", "gennbv", limits)
    con = connect(db)
    with pytest.raises(sqlite3.DatabaseError, match="never overwritten"):
        con.execute("UPDATE results SET auc_30 = 1.0")
    with pytest.raises(sqlite3.DatabaseError, match="never deleted"):
        con.execute("DELETE FROM results")
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    con.close()
    # an evaluation that dies (here: its memory limit) or overruns its time leaves no row
    # (named a memory-limit hit where the allocation failure shows in its output, else a failure)
    with pytest.raises(LeaderboardError, match="(failed|hit the memory limit) .* no row written"):
        submit(db, good_onnx, "dies", "geometry", Limits(memory_bytes=300 * 2**20, max_houses=1))
    with pytest.raises(LeaderboardError, match="passed the time limit of 1 s"):
        submit(db, good_onnx, "slow", "random", Limits(wall_s=1, max_houses=1))
    assert len(rows(db)) == 1


def test_hidden_track_needs_the_operator_seed(monkeypatch):
    from benchmark.tracks import track_episodes

    monkeypatch.delenv("HOUSES3K_HIDDEN_SEED", raising=False)
    monkeypatch.setattr("benchmark.tracks.OPERATOR_CONFIG", Path("/nonexistent/leaderboard.toml"))
    with pytest.raises(ValueError, match="HOUSES3K_HIDDEN_SEED"):
        track_episodes("hidden")
    monkeypatch.setenv("HOUSES3K_HIDDEN_SEED", "12345")
    a = track_episodes("hidden")
    assert len(a) == 12 and sum(len(g.houses) for g in a) == 60 and a[0].env.seed == 12345
    assert track_episodes("hidden")[3].houses == a[3].houses
    monkeypatch.setenv("HOUSES3K_HIDDEN_SEED", "999")
    assert [g.houses for g in track_episodes("hidden")] != [g.houses for g in a]


def test_outside_track_is_unseen_shapes_of_the_operators_seed_and_the_bunny(monkeypatch, tmp_path):
    from benchmark.scoring.intervals import OUTSIDE_STRATUM, geometry_scores, stratum
    from benchmark.tracks import OUTSIDE_SHAPES, track_episodes, track_size

    monkeypatch.delenv("HOUSES3K_OUTSIDE_SEED", raising=False)
    conf = tmp_path / "leaderboard.toml"
    monkeypatch.setattr("benchmark.tracks.OPERATOR_CONFIG", conf)
    with pytest.raises(ValueError, match="HOUSES3K_OUTSIDE_SEED or outside_seed"):
        track_episodes("outside")
    conf.write_text("outside_seed = 0\n")   # the seed training draws its shapes from
    with pytest.raises(ValueError, match="cannot be 0, the seed training mixes shapes from"):
        track_episodes("outside")
    conf.write_text("outside_seed = 41\n")
    (g,) = track_episodes("outside")
    assert g.houses[0] == "SHAPE_S41_0000" and g.houses[-1] == "stanford_bunny"
    assert len(g.houses) == OUTSIDE_SHAPES + 1 == track_size("outside")
    assert g.env.terminal_coverage == 0.96 and g.env.max_steps == 50
    monkeypatch.setenv("HOUSES3K_OUTSIDE_SEED", "seven")
    with pytest.raises(ValueError, match="HOUSES3K_OUTSIDE_SEED must be an integer"):
        track_episodes("outside")
    # each target is its own unit, in a stratum apart from the batches
    assert stratum("SHAPE_S41_0003") == (OUTSIDE_STRATUM, "SHAPE_S41_0003")
    assert stratum("BAT2_SETC_HOUSE7") == (2, stratum("BAT2_SETA_HOUSE7")[1])
    assert geometry_scores({"SHAPE_S41_0003": 0.5, "stanford_bunny": 1.0}) == {
        OUTSIDE_STRATUM: {"SHAPE_S41_0003": 0.5, "stanford_bunny": 1.0}}
    with pytest.raises(ValueError, match="a target is a house"):
        stratum("TEAPOT")


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


def test_leaderboard_page_in_headless_chromium(tmp_path):
    """The page ranks the rows by the track's metric, marks the baselines, lists an earlier
    protocol's row apart, and sorts on a header click."""
    from benchmark.leaderboard.db import connect, insert_row
    from benchmark.leaderboard.html import write_html
    from tests.benchmark.rows import episodes, result_doc

    browser = _chromium()
    if browser is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is needed for this test in CI (make setup installs it)")
        pytest.skip("no chromium on this machine")
    db = tmp_path / "lb.sqlite"
    con = connect(db)
    houses = [f"BAT12_SETA_HOUSE{n}" for n in range(1, 6)]
    for i, (name, base, steps) in enumerate([("circ27", True, 24), ("my policy", False, 9), ("random", True, 30)]):
        doc = result_doc(episodes(lambda h, s=steps: s, houses=houses), "gennbv")
        insert_row(con, name, "gennbv", f"sha{i}", "discrete", doc, baseline=base)
    with con:   # a row of protocol 1, before ceilings: listed apart, not ranked
        con.execute("INSERT INTO results (name, track, sha256, kind, submitted_at, episodes, solved_ratio, "
                    "mean_steps, mean_distance, auc_30, final_coverage_30, chamfer, chamfer_m, curve, eval_wall_s, "
                    "package_version, protocol_version, split_version, dataset_hash) VALUES ('old policy', "
                    "'gennbv', 'sha9', 'discrete', 'then', 5, 0.0, 30.0, 1.0, 0.95, 0.99, 0.1, 0.01, '[0.3, 0.99]', "
                    "1.0, '0.0.1', '1', 'v1', 'x')")
    con.close()
    page = write_html(db, tmp_path / "board.html")
    text = page.read_text()
    # ranked by the gennbv track's own metric, normalized AUC@30 (no early stop there), a part of the track
    # marked, the earlier protocol's row after the ranked ones, in a table of its own
    ranks = [text.index(f"data-v='{n}'") for n in ("my policy", "circ27", "random", "old policy")]
    assert ranks == sorted(ranks) and text.count("5 of 50 houses") == 4
    assert text.index("normalized AUC@30, mean") < text.index("Chamfer") and "table class='lb earlier'" in text
    assert "data-rank='1'" in text and text.count(">not declared<") == 1 and text.count(">n/a (baseline)<") == 2
    # each track says how sure its ceilings are
    assert "proven by the exact search on 300 of 300" in text and "never reached by design" in text
    # click the "normalized AUC" header (ascending) after load, then dump the DOM
    clicker = tmp_path / "click.html"
    clicker.write_text(text.replace(
        "</body>", "<script>document.querySelector(\"th[data-key='normalized_auc_30']\").click();</script></body>"))
    flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
    ]
    dom = subprocess.run(
        [browser, *flags, "--dump-dom", clicker.as_uri()], capture_output=True, text=True, timeout=120
    ).stdout
    assert dom.count('<tr class="baseline') == 2 and dom.count('<tr class="submission') == 2
    order = [dom.index(f'data-v="{n}"') for n in ("random", "circ27", "my policy")]
    assert order == sorted(order), "sorting by normalized AUC (ascending) did not reorder the rows"
    shot = tmp_path / "board.png"
    subprocess.run(
        [browser, *flags, f"--screenshot={shot}", "--window-size=1200,1400", page.as_uri()],
        capture_output=True,
        timeout=120,
    )
    assert shot.exists() and shot.stat().st_size > 10_000
    out = Path(os.environ.get("BENCHMARK_SCREENSHOT_DIR", tmp_path))
    out.mkdir(parents=True, exist_ok=True)
    if out != tmp_path:
        shutil.copy(shot, out / "leaderboard.png")


def test_benchmark_run_of_one_tiny_batch_resumes(tmp_path):
    from benchmark import runs
    from benchmark.protocol import Budget

    b = Budget("tiny", episodes=2, train_eval_houses=1, test_eval_houses=1, train_max_steps=8, prepare=False)
    t0 = time.perf_counter()
    doc = runs.run_batch("geometry", 1, b, tmp_path, workers=1, progress=False, runs=tmp_path / "apart")
    elapsed = time.perf_counter() - t0
    assert doc["train_episodes"] == 2 and doc["dataset_version"]["dataset_hash"]
    assert 0 < doc["train_wall_s"] <= doc["wall_s"] <= elapsed + 0.5   # training counted once
    # the training run went to its own directory: the result directory holds only result files
    assert (tmp_path / "apart" / "geometry_batch01_tiny" / "policy.zip").exists() and not (tmp_path / "runs").exists()
    for key in ("train/scanrl", "train/circ27", "test/scanrl", "test/circ27"):
        s = doc["results"][key]["summary"]
        assert s["episodes"] == 1 and 0 <= s["solved_ratio"] <= 1
    test_house = doc["results"]["test/scanrl"]["episodes"][0]["house"]
    assert test_house in load_split("geometry", 1).test
    assert doc["results"]["test/circ27"]["episodes"][0]["steps"] <= 27
    path = tmp_path / "geometry" / "batch_01.json"
    before = path.read_bytes()
    again = runs.run_batch("geometry", 1, b, tmp_path, workers=1, progress=False)  # resumed: nothing redone
    assert again == doc and path.read_bytes() == before
    # a batch scored on another dataset version is scored again, not passed off as this one's
    stale = json.loads(before)
    stale["dataset_version"] = {**stale["dataset_version"], "dataset_hash": "0" * 64}
    path.write_text(json.dumps(stale))
    rescored = runs.run_batch("geometry", 1, b, tmp_path, workers=1, progress=False, runs=tmp_path / "apart")
    assert rescored["dataset_version"] == doc["dataset_version"] == json.loads(path.read_text())["dataset_version"]
    md, csv_path, png = runs.table3(tmp_path, "tiny")
    assert "| 1 |" in md.read_text() and png.stat().st_size > 0 and csv_path.exists()


def test_gennbv_protocol_table_has_every_method(tmp_path):
    from benchmark import runs
    from benchmark.protocol import Budget

    md = runs.run_gennbv(
        out=tmp_path,
        houses=1,
        workers=1,
        progress=False,
        budget=Budget("tiny", episodes=1, train_eval_houses=1, train_max_steps=4),
    )
    text = md.read_text()
    for label in (
        "| random |",
        "| uniform hemisphere",
        "| information gain |",
        "| greedy oracle |",
        "| scan-rl |",
        "gennbv (published only)",
    ):
        assert label in text, label
    assert f"Dataset {DATASET_VERSION['generator_version']} (`{DATASET_VERSION['dataset_hash'][:16]}...`)." in text
    doc = json.loads((tmp_path / "gennbv" / "circ27.json").read_text())
    (ep,) = doc["episodes"]
    assert ep["house"] == "BAT12_SETA_HOUSE1" and len(ep["coverage"].split()) == 28  # circ27: 27 steps, no early stop


def test_a_dataset_of_another_version_is_refused(small_dataset, tmp_path):
    from benchmark.splits import SplitError, check_dataset

    root, _ = small_dataset  # 4 houses: not the full dataset the splits were made for
    with pytest.raises(SplitError, match=f"is not the {DATASET_VERSION['dataset_hash'][:16]}"):
        check_dataset(root, "geometry")
    with pytest.raises(SplitError, match="manifest.json: missing"):
        check_dataset(tmp_path, "geometry")
    check_dataset(None, "geometry")


def test_a_refused_dataset_names_the_library_versions_that_differ(small_dataset, tmp_path):
    from benchmark.splits import SplitError, check_dataset

    root, manifest = small_dataset
    other = tmp_path / "other"
    other.mkdir()
    doc = dict(manifest, libraries={**manifest["libraries"], "manifold3d": "3.5.5"})
    (other / "manifest.json").write_text(json.dumps(doc))
    with pytest.raises(SplitError) as err:
        check_dataset(other, "geometry")
    assert f"manifold3d {DATASET_VERSION['libraries']['manifold3d']} (published) vs 3.5.5 (here)" in str(err.value)
    # same versions, other files: the message says that the versions are not the cause
    doc = dict(manifest, libraries=DATASET_VERSION["libraries"], generator_version=DATASET_VERSION["generator_version"])
    (other / "manifest.json").write_text(json.dumps(doc))
    with pytest.raises(SplitError, match="versions match, so the seed, the settings or the files differ"):
        check_dataset(other, "geometry")


def test_a_policy_is_scored_through_the_sensor_its_card_declares_and_its_row_says_so(tmp_path):
    import shutil

    from benchmark.leaderboard.db import connect, insert_row, rows
    from benchmark.leaderboard.html import render_track
    from benchmark.leaderboard.ranking import table_text
    from benchmark.scoring.against_ceilings import score_track
    from scanrl.agents.policy_card import policy_sensor
    from tests.benchmark.onnx_models import brightness_policy

    gray = brightness_policy(tmp_path / "gray.onnx")
    depth = tmp_path / "depth.onnx"
    shutil.copy(gray, depth)
    (tmp_path / "depth.json").write_text(json.dumps({"env": {"sensor": "depth"}}))
    assert policy_sensor(gray) == "gray" and policy_sensor(depth) == "depth"
    plain = score_track(str(gray), "gennbv", max_houses=1, workers=1)
    seen = score_track(str(depth), "gennbv", max_houses=1, workers=1)
    assert (plain["sensor"], seen["sensor"]) == ("gray", "depth")
    # the same model sees other frames through another sensor, so it flies another path
    assert plain["episodes"][0]["coverage"] != seen["episodes"][0]["coverage"]
    assert score_track("circ27", "gennbv", max_houses=1, workers=1)["sensor"] is None
    db = tmp_path / "lb.sqlite"
    con = connect(db)
    insert_row(con, "depth policy", "gennbv", "s1", "discrete", {**seen, "eval_wall_s": 1.0}, False)
    insert_row(con, "gray policy", "gennbv", "s2", "discrete", {**plain, "eval_wall_s": 1.0}, False)
    con.close()
    assert {r["name"]: r["sensor"] for r in rows(db)} == {"depth policy": "depth", "gray policy": "gray"}
    text = table_text(db, "gennbv")
    assert "sensor" in text.splitlines()[2] and " depth " in text and " gray " in text
    assert ">depth</td>" in render_track(db, "gennbv")
    (tmp_path / "depth.json").write_text(json.dumps({"env": {"sensor": "sonar"}}))
    with pytest.raises(ValueError, match="sensor must be one of"):
        policy_sensor(depth)
