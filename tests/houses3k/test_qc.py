import numpy as np
import pytest

from houses3k.builder import build_house
from houses3k.mesh.groundtruth import ground_truth_points
from houses3k.qc.campaign import check_house, representatives
from houses3k.qc.config import QCConfig
from houses3k.qc.sfm import umeyama

# smaller images and fewer views, at the default thresholds; the check itself (pycolmap SIFT,
# matching, mapping, alignment, SfM coverage) is the real one. The cameras stand a little closer than
# the default's, which give the smaller views back some of the pixels per metre they lose
SMALL = QCConfig(width=480, height=360, azimuths=18, elevations_deg=(15.0, 35.0), max_features=2048,
                 neighbours=2, distance_factor=0.6)


@pytest.mark.slow
def test_a_textured_house_passes_and_its_known_bad_controls_fail():
    house = build_house("BAT1_SETA_HOUSE3")
    gt, _ = ground_truth_points(house.geometry, 0)
    textured, ev = check_house(house, gt, SMALL)
    assert textured.passed, textured.failure
    assert textured.registered >= 0.9 * SMALL.n_views and textured.camera_error < 0.02
    assert len(ev["aligned_points"]) == textured.points and set(textured.phase_seconds) == {
        "render", "extract", "match", "map", "texture"}
    assert 0.0 < textured.repetition < SMALL.max_repetition
    for control in ("flat_grey", "tiled_0.5m"):
        bad, _ = check_house(house, gt, SMALL, control=control)
        assert not bad.passed and bad.control == control, control
        assert bad.sfm_coverage < 0.5 * textured.sfm_coverage and bad.registered < 0.5 * SMALL.n_views, control


def test_umeyama_recovers_a_similarity():
    rng = np.random.default_rng(0)
    src = rng.normal(size=(50, 3))
    a = 0.7
    R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    dst = 2.5 * src @ R.T + np.array([1.0, -2.0, 3.0])
    s, R2, t = umeyama(src, dst)
    assert s == pytest.approx(2.5) and np.allclose(R2, R) and np.allclose(t, [1, -2, 3])


def test_representatives_are_deterministic_and_distinct():
    a = representatives(6, "A", 0)
    assert a == representatives(6, "A", 0) and len(set(a)) == 2 and all(1 <= n <= 50 for n in a)
    assert len({tuple(representatives(b, s, 0)) for b in range(1, 13) for s in "ABCDE"}) > 30


def test_qc_config_is_a_cli(tmp_path, capsys):
    from houses3k.cli import main

    rc = main(["qc", "--out", str(tmp_path / "missing")])
    assert rc == 2 and "does not exist" in capsys.readouterr().err


def test_matching_pairs_close_the_circle():
    from houses3k.qc.views import view_pairs

    cfg = QCConfig()
    pairs = set(view_pairs(cfg))
    n_el = len(cfg.elevations_deg)
    last_az = [(cfg.azimuths - 1) * n_el + e for e in range(n_el)]
    first_az = list(range(n_el))
    # views of the last azimuth are matched with views of the first: the path has no end
    assert all((a, b) in pairs for a in first_az for b in last_az)
    assert all(0 <= a < b < cfg.n_views for a, b in pairs)
    assert len(pairs) < 12 * cfg.n_views          # far fewer than exhaustive (5,778)


def test_the_qc_writes_its_redesigns_in_the_adoptable_format(modules_copy):
    from houses3k.model.vocabulary import load_vocabulary
    from houses3k.qc.campaign import SetTextures
    from houses3k.qc.report import redesigns_toml

    state = {(9, "B"): SetTextures(9, "B", detail=1.6, variant=1, contrast=1.0, tries=2,
                                   history=[{"detail": 1.0, "variant": 0, "contrast": 0.0,
                                             "failures": ['BAT9_SETB_HOUSE12: registered 7/108 (6%) < 90%']}]),
             (9, "C"): SetTextures(9, "C")}
    final = {"BAT9_SETB_HOUSE12": {"house": "BAT9_SETB_HOUSE12", "passed": True, "registered": 102,
                                   "views": 108, "sfm_coverage": 0.71}}
    (modules_copy / "texture_redesigns.toml").write_text(redesigns_toml(state, final, seed=0))
    red = load_vocabulary(modules_copy).redesigns
    assert set(red) == {(0, 9, "B")}                     # a set left at the defaults is not listed
    assert (red[(0, 9, "B")]["detail"], red[(0, 9, "B")]["variant"], red[(0, 9, "B")]["contrast"]) == (1.6, 1, 1.0)
    reason = red[(0, 9, "B")]["reason"]
    assert "try 1: BAT9_SETB_HOUSE12: registered 7/108" in reason and "After try 2" in reason and "102/108" in reason


def test_the_overlay_leaves_out_points_behind_the_visible_surface(tmp_path):
    from PIL import Image

    from houses3k.qc.report import overlay_picture
    from houses3k.render.camera import Camera

    cam = Camera().resized(64, 48)
    Image.new("RGB", (64, 48), (255, 255, 255)).save(tmp_path / "view.png")
    pose = np.eye(4)                                   # camera at the origin looking down +z
    depth = np.full((48, 64), 2.0, dtype=np.float32)   # a wall 2 m away
    front = np.array([[0.0, 0.0, 2.0]])                # on the wall: seen
    behind = np.array([[0.5, 0.0, 4.0]])               # behind it: hidden
    overlay_picture(tmp_path / "view.png", np.vstack([front, behind]), pose, cam, tmp_path / "a.png", depth=depth)
    overlay_picture(tmp_path / "view.png", np.vstack([front, behind]), pose, cam, tmp_path / "b.png")
    def red(p):
        right = np.asarray(Image.open(p))[:, 64 + 8:]
        return int(((right[..., 0] == 230) & (right[..., 1] == 30)).sum())
    assert red(tmp_path / "a.png") == 1 and red(tmp_path / "b.png") == 2


def test_a_set_out_of_tries_keeps_its_best_try_not_its_last(tmp_path):
    import json

    from houses3k.qc.campaign import SetTextures, _best_try, _result_path

    cfg = QCConfig(min_registered=0.9, min_coverage=0.3)   # thresholds under which every try below fails
    reps = representatives(5, "C", 0)
    def result(n, registered, coverage):
        return {"house": f"BAT5_SETC_HOUSE{n}", "passed": False, "registered": registered, "views": 108,
                "sfm_coverage": coverage, "camera_error": 0.001}
    tries = [({"detail": 1.0, "variant": 0, "contrast": 0.0}, 60),
             ({"detail": 1.6, "variant": 1, "contrast": 1.0}, 88)]   # the best
    for params, reg in tries:
        for n in reps:
            _result_path(tmp_path, f"BAT5_SETC_HOUSE{n}", cfg=cfg, **params).write_text(json.dumps(result(n, reg, 0.7)))
    st = SetTextures(5, "C", detail=2.56, variant=2, contrast=2.0, history=[{**p, "failures": []} for p, _ in tries])
    last = [result(n, 20, 0.2) for n in reps]                         # the third try did worst
    params, rs = _best_try(st, last, tmp_path, cfg, 0)
    assert params == tries[1][0] and all(r["registered"] == 88 for r in rs)
    better_last = [result(n, 100, 0.8) for n in reps]
    assert _best_try(st, better_last, tmp_path, cfg, 0) is None


def test_the_report_shows_each_redesigned_house_before_and_after():
    from houses3k.qc.report import report_markdown

    house = {"house": "BAT9_SETB_HOUSE12", "registered": 102, "views": 108, "points": 900,
             "reprojection_error_px": 0.3, "camera_error": 0.001, "sfm_coverage": 0.71, "tries": 2,
             "passed": True, "failure": "", "detail": 1.6, "variant": 1, "contrast": 1.0}
    report = {"passed": 1, "total": 1, "houses": [house],
              "config": {"min_registered": 0.9, "azimuths": 36, "elevations_deg": [12, 30, 50],
                         "max_camera_error": 0.02, "min_coverage": 0.3, "coverage_threshold_m": 0.25},
              "redesigned": [{"batch": 9, "set": "B",
                              "history": [{"detail": 1.0, "variant": 0, "contrast": 0.0, "failures": ["x"]}],
                              "final": {"detail": 1.6, "variant": 1, "contrast": 1.0}}]}
    md = report_markdown(report)
    assert "![BAT9_SETB_HOUSE12 before](pictures/BAT9_SETB_HOUSE12_d1_v0.png)" in md
    assert "![BAT9_SETB_HOUSE12 after](pictures/BAT9_SETB_HOUSE12_d1.6_v1_c1.png)" in md


def test_qc_house_reports_named_houses_and_fails_on_a_bad_id(tmp_path, capsys):
    import json

    from houses3k.cli import main

    out = tmp_path / "probe.json"
    # tiny views (SIFT on them doubled, so that some register): the exit code says whether the house passed
    rc = main(["qc-house", "BAT1_SETA_HOUSE3", "--azimuths", "12", "--elevations-deg", "20", "40", "--width", "240",
               "--height", "180", "--first-octave", "-1", "--workers", "1", "--json", str(out)])
    doc = json.loads(out.read_text())
    (row,) = doc["houses"]
    assert doc["config"]["azimuths"] == 12 and doc["config"]["elevations_deg"] == [20.0, 40.0]
    assert row["house"] == "BAT1_SETA_HOUSE3" and row["views"] == 24 and 0 < row["registered"] <= 24
    assert rc == (0 if row["passed"] else 1)
    printed = capsys.readouterr().out
    assert printed.startswith("BAT1_SETA_HOUSE3: " + ("pass" if row["passed"] else "FAIL"))
    assert f"registered {row['registered']}/24" in printed

    assert main(["qc-house", "BAT1_SETA_HOUSE3", "BAT13_SETA_HOUSE3", "--json", str(tmp_path / "no.json")]) == 2
    assert "BAT13_SETA_HOUSE3" in capsys.readouterr().err and not (tmp_path / "no.json").exists()


def test_publishing_a_report_keeps_one_picture_a_batch_and_the_redesigns_as_jpeg(tmp_path):
    import json

    from PIL import Image

    from houses3k.qc.report import publish_report

    def house(hid, tries=1, **tex):
        return {"house": hid, "registered": 108, "views": 108, "points": 900, "reprojection_error_px": 0.3,
                "camera_error": 0.001, "sfm_coverage": 0.7, "tries": tries, "passed": True, "failure": "",
                "detail": 1.0, "variant": 0, "contrast": 0.0, **tex}
    houses = [house("BAT1_SETA_HOUSE3"), house("BAT1_SETB_HOUSE7"),
              house("BAT5_SETA_HOUSE2", tries=2, detail=1.6, variant=1, contrast=1.0),   # adopted earlier
              house("BAT9_SETB_HOUSE12", tries=2, detail=1.6, variant=1, contrast=1.0)]  # redesigned here
    report = {"passed": 4, "total": 4, "houses": houses, "seed": 0, "generator_version": "9.9.9",
              "config": {"min_registered": 0.9, "azimuths": 36, "elevations_deg": [12.0, 30.0, 50.0],
                         "max_camera_error": 0.02, "min_coverage": 0.3, "coverage_threshold_m": 0.25,
                         "width": 640, "height": 480, "distance_factor": 0.75},
              "redesigned": [{"batch": 9, "set": "B",
                              "history": [{"detail": 1.0, "variant": 0, "contrast": 0.0, "failures": ["x"]}],
                              "final": {"detail": 1.6, "variant": 1, "contrast": 1.0}}]}
    qc = tmp_path / "data" / "qc"
    (qc / "pictures").mkdir(parents=True)
    (qc / "report.json").write_text(json.dumps(report))
    for name in ("BAT1_SETA_HOUSE3_d1_v0", "BAT1_SETB_HOUSE7_d1_v0", "BAT5_SETA_HOUSE2_d1.6_v1_c1",
                 "BAT9_SETB_HOUSE12_d1.6_v1_c1"):
        Image.new("RGB", (8, 6), (200, 10, 10)).save(qc / "pictures" / f"{name}.png")
    dest = tmp_path / "docs"
    (dest / "pictures").mkdir(parents=True)
    (dest / "pictures" / "BAT2_SETA_HOUSE1_d1_v0.jpg").write_bytes(b"stale")
    (dest / "probe.md").write_text("kept")

    # the before picture of the redesign is missing: an error naming it, nothing written
    with pytest.raises(FileNotFoundError, match="BAT9_SETB_HOUSE12_d1_v0.png"):
        publish_report(qc, dest)
    assert not (dest / "report.md").exists() and (dest / "pictures" / "BAT2_SETA_HOUSE1_d1_v0.jpg").exists()

    Image.new("RGB", (8, 6), (10, 10, 200)).save(qc / "pictures" / "BAT9_SETB_HOUSE12_d1_v0.png")
    written = publish_report(qc, dest)
    assert sorted(p.name for p in (dest / "pictures").iterdir()) == sorted(written) == sorted(
        ["BAT1_SETA_HOUSE3_d1_v0.jpg", "BAT5_SETA_HOUSE2_d1.6_v1_c1.jpg", "BAT9_SETB_HOUSE12_d1.6_v1_c1.jpg",
         "BAT9_SETB_HOUSE12_d1_v0.jpg"])            # one a batch, the redesign before and after
    assert Image.open(dest / "pictures" / "BAT1_SETA_HOUSE3_d1_v0.jpg").format == "JPEG"
    md = (dest / "report.md").read_text()
    assert "(pictures/BAT1_SETA_HOUSE3_d1_v0.jpg)" in md and ".png)" not in md
    assert "640x480, 0.75 of the framing distance" in md and "Houses of generator 9.9.9, dataset seed 0." in md
    assert "adopted from an earlier run" in md and "BAT5_SETA" in md.split("adopted")[1].split("\n")[0]
    assert "BAT9_SETB" not in md.split("adopted")[1].split("\n")[0]
    assert (dest / "probe.md").read_text() == "kept" and json.loads((dest / "report.json").read_text()) == report

    written = publish_report(qc, dest, pictures_per_batch=2)   # two a batch: batch 1 shows both
    assert "BAT1_SETB_HOUSE7_d1_v0.jpg" in written and (dest / "pictures" / "BAT1_SETB_HOUSE7_d1_v0.jpg").exists()
    assert "_Pictures: the first 2 samples of each batch" in (dest / "report.md").read_text()


def test_qc_results_cached_under_another_generator_are_not_reused(tmp_path, monkeypatch):
    import json

    from houses3k.qc import campaign

    cfg = QCConfig()
    n = representatives(7, "A", 0)[0]
    old = campaign._result_path(tmp_path, f"BAT7_SETA_HOUSE{n}", 1.0, 0, 0.0, cfg)
    old.write_text(json.dumps({"house": f"BAT7_SETA_HOUSE{n}", "passed": True}))
    monkeypatch.setattr(campaign, "GENERATOR_VERSION", "99.0.0")   # the same id, built by another generator
    assert not campaign._result_path(tmp_path, f"BAT7_SETA_HOUSE{n}", 1.0, 0, 0.0, cfg).exists()
