"""Protocol 2 on the leaderboard: rows ranked by the track's metric with intervals, ties, the
probability of beating the next row, earlier protocols listed but not ranked, declared budgets."""
import json
import sqlite3

import numpy as np
import pytest

from benchmark.leaderboard.db import connect, insert_row, rows
from benchmark.leaderboard.ranking import api_rows, ranked, table_text
from benchmark.leaderboard.submission import budget_from_card, declared_budget
from benchmark.protocol import PROTOCOL_VERSION
from benchmark.scoring.against_ceilings import ceiling_scores, with_ceilings
from tests.benchmark.rows import CEILING, HOUSES, result_doc
from tests.benchmark.rows import episodes as _episodes


def test_episode_scores_against_the_ceiling():
    ep = _episodes(lambda h: 16)[0]
    s = ceiling_scores(ep, CEILING)
    assert s["view_efficiency"] == 0.5 and not s["beats_ceiling"]
    assert ceiling_scores({**ep, "auc_30": 0.5}, CEILING)["normalized_auc_30"] == 0.0
    assert ceiling_scores({**ep, "auc_30": 0.9}, CEILING)["normalized_auc_30"] == pytest.approx(100.0)
    fast = ceiling_scores({**ep, "steps": 6}, CEILING)
    assert fast["view_efficiency"] == 1.0 and fast["beats_ceiling"]
    assert ceiling_scores({**ep, "solved": False}, CEILING)["view_efficiency"] == 0.0
    with pytest.raises(KeyError, match="no ceiling for 1 house"):
        with_ceilings([ep], {})


def test_rows_rank_by_view_efficiency_with_ties_and_earlier_protocols_apart(tmp_path):
    db = tmp_path / "lb.db"
    con = connect(db)
    rng = np.random.default_rng(0)
    steps = {h: int(rng.integers(9, 14)) for h in HOUSES}
    a = insert_row(con, "a", "geometry", "sha-a", "discrete", result_doc(_episodes(steps.get)), baseline=False,
                   declared={"env_steps": 150000, "hardware": "1x H100"})
    b = insert_row(con, "b", "geometry", "sha-b", "discrete", result_doc(_episodes(steps.get)), baseline=False)
    c = insert_row(con, "circle", "geometry", "sha-c", "discrete", result_doc(_episodes(lambda h: 24)), baseline=True)
    best = insert_row(con, "best", "geometry", "sha-d", "discrete", result_doc(_episodes(lambda h: 8)), baseline=False)
    # a protocol-1 row: better solved ratio and AUC than any, but its scores mean something else
    with con:
        con.execute("INSERT INTO results (name, track, sha256, kind, submitted_at, episodes, solved_ratio, "
                    "mean_steps, mean_distance, auc_30, final_coverage_30, chamfer, chamfer_m, curve, eval_wall_s, "
                    "package_version, protocol_version, split_version, dataset_hash) VALUES ('old', 'geometry', "
                    "'sha-e', 'discrete', 'then', 48, 1.0, 5.0, 1.0, 0.99, 0.99, 0.1, 0.01, '[0.3, 0.99]', 1.0, "
                    "'0.0.1', '1', 'v1', 'x')")
    con.close()
    rs = ranked("geometry", rows(db, "geometry"))
    by = {r["id"]: r for r in rs}
    assert [r["id"] for r in rs[:4]][0] == best and by[best]["rank"] == 1 and not by[best]["tied"]
    assert by[best]["interval"]["value"] == pytest.approx(1.0)
    assert by[a]["tied"] and by[b]["tied"] and {by[a]["rank"], by[b]["rank"]} == {2, 3}
    assert by[c]["rank"] == 4 and by[c]["interval"]["hi"] < by[a]["interval"]["lo"]   # the circle: last, apart
    assert by[best]["p_better_than_next"] > 0.9 and by[c]["p_better_than_next"] is None
    old = rs[-1]
    assert old["name"] == "old" and old["rank"] is None and "protocol 1" in old["unranked"]
    assert by[a]["env_steps"] == 150000 and by[a]["hardware"] == "1x H100" and by[b]["env_steps"] is None
    # 3 batches x 8 geometries: too few for an interval to mean much, and the command's line says so
    from benchmark.cli import _row_line
    from benchmark.scoring.intervals import MIN_GEOMETRIES

    assert by[best]["geometries"] == 24 < MIN_GEOMETRIES and not by[best]["interval_meaningful"]
    assert "an interval over 24 geometries: too few to mean much" in _row_line(by[best])
    assert "too few" not in _row_line({**by[best], "interval_meaningful": True})
    text = table_text(db, "geometry")
    assert "=2" in text and "(protocol 1)" in text and "proven by the exact search on 300 of 300" in text
    got = api_rows(db, "geometry")
    json.dumps(got, allow_nan=False)   # JSON without inf or NaN
    assert got[0]["rank"] == 1 and len(got[0]["curve"]) == 31 and got[0]["interval"]["lo"] <= 1.0


def test_gennbv_ranks_by_normalized_auc(tmp_path):
    db = tmp_path / "lb.db"
    con = connect(db)
    slow = insert_row(con, "slow", "gennbv", "s1", "discrete", result_doc(_episodes(lambda h: 20), "gennbv"), False)
    fast = insert_row(con, "fast", "gennbv", "s2", "discrete", result_doc(_episodes(lambda h: 6), "gennbv"), False)
    con.close()
    rs = ranked("gennbv", rows(db, "gennbv"))
    assert [r["id"] for r in rs] == [fast, slow] and rs[0]["metric"] == "normalized_auc_30"


def test_an_older_database_gains_the_new_columns_and_keeps_its_rows(tmp_path):
    db = tmp_path / "old.db"
    old = sqlite3.connect(db)
    old.executescript("CREATE TABLE results (id INTEGER PRIMARY KEY AUTOINCREMENT, name TEXT NOT NULL, track TEXT "
                      "NOT NULL, sha256 TEXT NOT NULL, is_baseline INTEGER NOT NULL DEFAULT 0, kind TEXT NOT NULL, "
                      "submitted_at TEXT NOT NULL, episodes INTEGER NOT NULL, solved_ratio REAL, mean_steps REAL, "
                      "mean_distance REAL, auc_30 REAL, final_coverage_30 REAL, chamfer REAL, chamfer_m REAL, curve "
                      "TEXT NOT NULL, eval_wall_s REAL, package_version TEXT NOT NULL, protocol_version TEXT NOT "
                      "NULL, split_version TEXT NOT NULL, dataset_hash TEXT NOT NULL, UNIQUE (sha256, track, "
                      "episodes, protocol_version));"
                      "INSERT INTO results (name, track, sha256, kind, submitted_at, episodes, curve, "
                      "package_version, protocol_version, split_version, dataset_hash) VALUES ('circ27', 'random', "
                      "'baseline:circ27', 'discrete', 'then', 300, '[]', '0.0.1', '1', 'v1', 'x');")
    old.commit()
    old.close()
    got = rows(db, "random")
    assert len(got) == 1 and got[0]["view_efficiency"] is None and got[0]["stats"] is None
    assert ranked("random", got)[0]["rank"] is None
    # the same file may be scored again under the current protocol: the old row does not block it
    from benchmark.leaderboard.db import existing

    assert existing(connect(db), "baseline:circ27", "random") is None and PROTOCOL_VERSION != "1"


def test_declared_budgets_are_checked_and_read_from_a_card():
    assert declared_budget("150000", "5400", " 1x H100 ") == {"env_steps": 150000, "train_wall_s": 5400.0,
                                                            "hardware": "1x H100"}
    assert declared_budget(None, None, None) == {}
    for bad, match in ((("-1", None, None), "env_steps must be >= 0"), (("lots", None, None), "whole number"),
                       (("", None, None), "whole number"), ((None, None, ""), "1-120 printable ASCII"),
                       ((None, "1e400", None), "finite"), (("1_000", None, None), "whole number"),
                       ((None, "inf", None), "finite"), ((None, None, "x" * 121), "1-120 printable ASCII")):
        with pytest.raises(ValueError, match=match):
            declared_budget(*bad)
    card = {"env_steps": 133152, "wall_s": 1807.5, "machine": {"cpu": "AMD EPYC", "cores": 2}}
    assert budget_from_card(card) == {"env_steps": 133152, "train_wall_s": 1807.5, "hardware": "AMD EPYC, 2 cores"}
    assert budget_from_card({"training": {"env_steps": 10, "wall_s": 2.0}}) == {"env_steps": 10, "train_wall_s": 2.0}
    assert budget_from_card(None) == {}
