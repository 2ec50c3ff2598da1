"""The QC's known-bad controls and its criteria's margins."""
import math

import numpy as np
import pytest

from houses3k.builder import build_house
from houses3k.qc.config import QCConfig
from houses3k.qc.controls import CONTROLS, control_house, low_contrast, tiled_patch
from houses3k.qc.criteria import criteria_failures, criterion_ratios, margins, slack
from houses3k.qc.sfm import SfMRun, pair_rotation_errors
from houses3k.render.camera import orbit_pose


@pytest.fixture(scope="module")
def house():
    return build_house("BAT1_SETA_HOUSE3")


def _atlas(house):
    return house.geometry.__dict__["_atlas_cache"][house.meta["texture"]["texels_per_m"]]


@pytest.mark.parametrize("period_m", [0.5, 2.0])
def test_tiled_patch_repeats_at_its_period_and_is_a_piece_of_the_atlas(house, period_m):
    t = tiled_patch(house, period_m).texture
    side = int(round(period_m * house.meta["texture"]["texels_per_m"]))
    assert t.shape == house.texture.shape and t.dtype == np.uint8
    assert np.array_equal(t[side:2 * side], t[:side]) and np.array_equal(t[:, side:2 * side], t[:, :side])
    # the patch is found in the original atlas, and it is not one flat colour
    patch = t[:side, :side]
    H, W = house.texture.shape[:2]
    found = any(np.array_equal(house.texture[y:y + side, x:x + side], patch)
                for y in range(0, H - side + 1) for x in range(0, W - side + 1, 1)
                if house.texture[y, x].tolist() == patch[0, 0].tolist())
    assert found and patch.reshape(-1, 3).std(axis=0).max() > 3
    assert house.texture is not t   # the house itself is left alone


def test_low_contrast_keeps_the_mean_and_a_quarter_of_the_spread(house):
    atlas = _atlas(house)
    mask = np.zeros(house.texture.shape[:2], bool)
    for x0, y0, w, h in zip(atlas.x0, atlas.y0, atlas.w, atlas.h, strict=True):
        mask[y0:y0 + h, x0:x0 + w] = True
    before = house.texture[mask].astype(float)
    after = low_contrast(house).texture[mask].astype(float)
    assert np.allclose(after.mean(0), before.mean(0), atol=0.6)
    assert np.allclose(after.std(0), 0.25 * before.std(0), rtol=0.05, atol=0.3)


def test_every_control_is_a_house_with_the_same_geometry(house):
    for name in CONTROLS:
        c = control_house(house, name)
        assert c.geometry is house.geometry and c.id == house.id
    assert control_house(house, "flat_grey").texture is None
    with pytest.raises(ValueError, match="unknown QC control 'stripes'.*tiled_1m"):
        control_house(house, "stripes")


def _row(registered=108, camera_error=0.002, sfm_coverage=0.5, wrong_pair_share=0.0, control="", repetition=0.3):
    return {"house": "BAT1_SETA_HOUSE3", "registered": registered, "views": 108, "camera_error": camera_error,
            "sfm_coverage": sfm_coverage, "wrong_pair_share": wrong_pair_share, "control": control,
            "repetition": repetition, "repetition_shift_m": [0.0, 0.3]}


def test_ratios_pass_above_one_and_fail_below():
    cfg = QCConfig(min_registered=0.9, max_camera_error=0.02, min_coverage=0.1)
    r = criterion_ratios(_row(sfm_coverage=0.3, camera_error=0.01), cfg)
    assert r["SfM coverage"] == pytest.approx(3.0) and r["camera error"] == pytest.approx(2.0)
    assert r["registered views"] == pytest.approx(1 / 0.9)
    bad = _row(registered=10, camera_error=math.inf, sfm_coverage=0.0)
    assert criterion_ratios(bad, cfg)["camera error"] == 0.0
    assert len(criteria_failures(bad, cfg)) == 3 and criteria_failures(_row(), cfg) == []
    assert criteria_failures(_row(sfm_coverage=0.05), cfg) == ["SfM coverage 5.0% < 10.0%"]
    # a copy of itself fails however well SfM did; a flat texture has nothing to repeat
    assert criteria_failures(_row(repetition=0.9999), cfg) == ["texture repetition 0.9999 > 0.8500"]
    assert criterion_ratios(_row(repetition=0.0), cfg)["texture repetition"] == math.inf


def test_a_cached_result_is_judged_again_under_new_thresholds():
    from houses3k.qc.campaign import config_digest
    from houses3k.qc.criteria import judged

    row = {**_row(sfm_coverage=0.2), "passed": False, "failure": "SfM coverage 20.0% < 30.0%"}
    assert judged(row, QCConfig(min_coverage=0.1)) == {**row, "passed": True, "failure": ""}
    # thresholds do not shape the figures, so they do not name the cache; the settings that do, do
    assert config_digest(QCConfig(min_coverage=0.1)) == config_digest(QCConfig(min_coverage=0.3))
    assert config_digest(QCConfig(first_octave=0)) != config_digest(QCConfig(first_octave=-1))


def test_margins_are_the_closest_house_and_the_closest_control():
    cfg = QCConfig(min_registered=0.5, max_camera_error=0.02, min_coverage=0.1)
    houses = [_row(sfm_coverage=0.5), _row(sfm_coverage=0.15)]   # the second passes coverage by 1.5x
    controls = [_row(registered=10, control="flat_grey"),          # fails registration by 5.4x
                _row(sfm_coverage=0.04, control="tiled_1m")]      # fails coverage by 2.5x
    m = margins(houses, controls, cfg)
    assert m["houses_passed"] == 2 and m["controls_failed"] == 2
    assert m["pass"]["factor"] == pytest.approx(1.5) and m["pass"]["criterion"] == "SfM coverage"
    assert m["fail"]["factor"] == pytest.approx(2.5) and m["fail"]["control"] == "tiled_1m"
    assert m["resolving_power"] == pytest.approx(1.5)
    assert m["by_control"]["tiled_1m"] == {"failed": 1, "total": 1, "fail_factor": pytest.approx(2.5),
                                           "closest": "BAT1_SETA_HOUSE3"}
    # a control that passes makes the fail side's factor below 1
    assert margins(houses, [_row(control="tiled_2m")], cfg)["fail"]["factor"] < 1
    assert slack(_row(sfm_coverage=0.15), cfg) == (pytest.approx(1.5), "SfM coverage")


def test_pair_rotation_errors_are_zero_for_the_truth_and_catch_a_wrong_pair():
    poses = np.stack([orbit_pose(az, 20.0, 10.0) for az in (0.0, 10.0, 20.0)])
    pairs = np.array([[0, 1], [1, 2], [0, 2]])
    r = poses[:, :3, :3]
    true = np.stack([r[b].T @ r[a] for a, b in pairs])
    wrong = true.copy()
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    wrong[2] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ true[2]
    missing = true.copy()
    missing[1] = np.nan
    run = SfMRun(None, {}, pairs, true, 10, 10)
    assert np.allclose(pair_rotation_errors(run, poses), 0.0, atol=1e-4)
    err = pair_rotation_errors(SfMRun(None, {}, pairs, wrong, 10, 10), poses)
    assert err[2] == pytest.approx(30.0, abs=1e-4) and err[0] < 1e-4
    assert np.isinf(pair_rotation_errors(SfMRun(None, {}, pairs, missing, 10, 10), poses)[1])


def test_the_report_shows_each_control_beside_its_house_and_the_margins(tmp_path):
    from dataclasses import asdict

    from houses3k.qc.report import margins_plot, report_markdown

    cfg = QCConfig(min_registered=0.5, min_coverage=0.1)
    extra = {"points": 900, "reprojection_error_px": 0.5, "tries": 1, "detail": 1.0, "variant": 0, "contrast": 0.0}
    house = {**_row(sfm_coverage=0.25), **extra, "passed": True, "failure": ""}
    controls = [{**_row(registered=9, sfm_coverage=0.004, control=n), **extra, "passed": False, "failure": "x"}
                for n in CONTROLS]
    report = {"passed": 1, "total": 1, "houses": [house], "redesigned": [], "controls": controls,
              "config": {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(cfg).items()},
              "margins": margins(houses=[house], controls=controls, cfg=cfg)}
    md = report_markdown(report)
    assert "Pass margin 2.00x" in md and "Fail margin 25.00x" in md and "5 of 5 fail" in md
    assert "| BAT1_SETA_HOUSE3 | tiled_1m | 9/108 |" in md
    assert md.index("| BAT1_SETA_HOUSE3 | generated |") < md.index("| BAT1_SETA_HOUSE3 | tiled_0.5m |")
    assert "![BAT1_SETA_HOUSE3 flat_grey](pictures/BAT1_SETA_HOUSE3_d1_v0_flat_grey.png)" in md
    margins_plot(report, tmp_path / "margins.png")
    from PIL import Image

    assert Image.open(tmp_path / "margins.png").size[0] > 300


def test_every_tiled_control_repeats_beyond_the_threshold_and_the_house_does_not(house):
    from houses3k.qc.repetition import house_repetition

    limit = QCConfig().max_repetition
    own = house_repetition(house)
    assert own["repetition"] < limit
    for period in (0.5, 1.0, 2.0):
        rep = house_repetition(control_house(house, f"tiled_{period:g}m"))
        assert rep["repetition"] > 0.99, period
        # found at the period itself (or a multiple), along a texel axis
        assert max(abs(c) for c in rep["shift_m"]) % period == pytest.approx(0.0, abs=0.03), (period, rep)
    # contrast does not change what repeats, and a house without a texture has nothing that does
    assert house_repetition(control_house(house, "contrast_0.25"))["repetition"] == pytest.approx(
        own["repetition"], abs=0.01)
    assert house_repetition(control_house(house, "flat_grey"))["repetition"] == 0.0


def test_repetition_tells_a_copied_patch_from_a_regular_lattice_with_its_own_grain():
    from houses3k.qc.repetition import texture_repetition

    rng = np.random.default_rng(0)
    tpm, H, W = 50.0, 300, 400
    mask = np.ones((H, W), bool)
    # bricks 0.3 m x 0.1 m: dark mortar lines on a lattice, every brick its own shade, every texel its grain
    y, x = np.mgrid[:H, :W]
    course = y // 5
    brick = (x + (course % 2) * 7) // 15
    shade = rng.normal(0, 12, (course.max() + 1, brick.max() + 2))[course, brick]
    lattice = np.where((y % 5 == 0) | ((x + (course % 2) * 7) % 15 == 0), 110.0, 150.0)
    wall = np.clip(lattice + shade + rng.normal(0, 15, (H, W)), 0, 255).astype(np.uint8)
    own = texture_repetition(wall, mask, tpm)
    assert own["repetition"] < 0.6
    side = 50   # a 1 m patch, tiled
    tiled = np.tile(wall[:side, :side], (H // side, W // side))
    rep = texture_repetition(tiled, mask, tpm)
    assert rep["repetition"] > 0.99 and max(abs(c) for c in rep["shift_m"]) % 1.0 == pytest.approx(0.0, abs=1e-6)
    # the texels outside the charts are never compared (the blur reaches a texel or two past a
    # chart's edge): a copy there does not count
    part = mask.copy()
    part[:, W // 2:] = False
    half = wall.copy()
    half[:, W // 2:] = np.tile(wall[:, :50], (1, 4))
    assert texture_repetition(half, part, tpm)["repetition"] == pytest.approx(
        texture_repetition(wall, part, tpm)["repetition"], abs=0.01)
    with pytest.raises(ValueError, match="chart mask"):
        texture_repetition(wall, mask[:10], tpm)


def test_a_published_report_is_judged_again_and_a_repeating_control_that_sfm_passed_fails(tmp_path):
    """qc-rejudge: the SfM figures stay as measured; the repetition figure each result lacked is
    computed from its house built again; the tiled control that SfM reconstructed fails now."""
    import json
    from dataclasses import asdict

    from houses3k.qc.campaign import rejudge
    from houses3k.version import GENERATOR_VERSION

    def made_before(**kw):
        r = {**_row(**kw), "points": 900, "reprojection_error_px": 0.5, "tries": 1, "detail": 1.0, "variant": 0,
             "contrast": 0.0, "passed": True, "failure": ""}
        del r["repetition"], r["repetition_shift_m"]
        return r

    house_row, control = made_before(sfm_coverage=0.3), made_before(sfm_coverage=0.3, control="tiled_2m")
    old = QCConfig(min_registered=0.5, min_coverage=0.1)
    report = {"passed": 1, "total": 1, "houses": [house_row], "controls": [control], "redesigned": [], "seed": 0,
              "generator_version": GENERATOR_VERSION,
              "config": {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(old).items()
                         if k != "max_repetition"},
              "margins": margins([], [], old)}
    (tmp_path / "report.json").write_text(json.dumps(report))
    got = rejudge(tmp_path, QCConfig(min_registered=0.5, min_coverage=0.1), workers=1, progress=False)
    assert got["passed"] == 1 and got["houses"][0]["repetition"] < 0.85
    c = got["controls"][0]
    assert not c["passed"] and c["failure"].startswith("texture repetition") and c["sfm_coverage"] == 0.3
    assert got["margins"]["controls_failed"] == 1 and got["config"]["max_repetition"] == 0.85
    assert json.loads((tmp_path / "report.json").read_text())["controls"][0]["repetition"] == c["repetition"]
    assert "texture repetition <= 0.85" in (tmp_path / "report.md").read_text()
    assert (tmp_path / "margins.png").stat().st_size > 0
    # a report on houses of another generator cannot be built again
    (tmp_path / "report.json").write_text(json.dumps({**report, "generator_version": "0.1.0"}))
    with pytest.raises(ValueError, match="generator 0.1.0"):
        rejudge(tmp_path, progress=False)
