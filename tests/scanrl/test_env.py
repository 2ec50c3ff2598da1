import gymnasium as gym
import numpy as np
import pytest

import scanrl  # noqa: F401  (registers the ids)
from scanrl.baselines import circular_plan, run_episode
from scanrl.config import EnvConfig, single_house_config
from scanrl.env import ScanEnv
from scanrl.recon.coverage import coverage_kdtree
from scanrl.recon.tsdf import TSDFConfig, refuse_all

HOUSE = "BAT1_SETA_HOUSE3"


@pytest.fixture(scope="module")
def env():
    return ScanEnv(house=HOUSE, config=single_house_config(levels=3, keep_frames=True, max_steps=40))


# the continuous actions are in the paper's degrees and units on purpose; agents rescale them
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized:UserWarning")
def test_check_env_passes_for_both_ids():
    from gymnasium.utils.env_checker import check_env

    for env_id in ("ScanRL-v0", "ScanRLContinuous-v0"):
        e = gym.make(env_id, house=HOUSE)
        check_env(e.unwrapped, skip_render_check=True)
        obs, info = e.reset(seed=1)
        assert obs.shape == (6, 84, 84) and obs.dtype == np.uint8
        assert (obs == obs[0]).all()          # the reset frame is repeated
        assert info["scale"] > 1


def test_house_fits_the_scene_sphere(env):
    env.reset(seed=0)
    t = env.target
    assert np.linalg.norm(t.vertices, axis=1).max() == pytest.approx(75.0, rel=1e-6)
    assert t.vertices[:, 2].min() == pytest.approx(0.0, abs=1e-9)


def test_reward_equals_the_formula_and_coverage_the_kdtree_definition(env):
    obs, info = env.reset(seed=0)
    prev = info["coverage"]
    for a in circular_plan("circ2", env)[:14]:
        obs, r, term, trunc, info = env.step(a)
        if term:
            assert r == 100.0 and info["coverage"] > 0.96
            break
        expected = 1.0 * 100 * (info["coverage"] - prev) - 0.02 * info["distance_moved"] - 2.0
        assert r == pytest.approx(expected, abs=1e-9)
        assert sum(info["reward_terms"].values()) == pytest.approx(r)
        kd = coverage_kdtree(env.reconstruction_points(), env.target.gt_points, 2.8)
        assert info["coverage"] == pytest.approx(kd, abs=1e-12)
        prev = info["coverage"]
    assert info["coverage"] > 0.5


def test_incremental_fusion_matches_the_paper_refusion():
    cfg = single_house_config(levels=3, keep_frames=True, tsdf=TSDFConfig(voxel=2.0), coverage_threshold=2.8)
    e = ScanEnv(house=HOUSE, config=cfg)
    e.reset(seed=0)
    for a in circular_plan("circ3", e)[:10]:
        e.step(a)
    c = e.depth_camera
    dense = refuse_all(e.frames, cfg.tsdf, (c.fx, c.fy, c.cx, c.cy), dense=True)
    same_kernel = refuse_all(e.frames, cfg.tsdf, (c.fx, c.fy, c.cx, c.cy), dense=False)
    assert np.array_equal(same_kernel.tsdf, e.grid.tsdf) and np.array_equal(same_kernel.weight, e.grid.weight)
    cov_dense = e.target.probe.coverage(dense)
    assert abs(cov_dense - e.coverage) < 0.01                # within one percentage point
    a, b = dense.surface_mask(), e.grid.surface_mask()
    assert (a & b).sum() / (a | b).sum() > 0.6


def test_circular_paths_visit_the_reference_poses():
    env = ScanEnv(house=HOUSE, config=single_house_config(levels=3, terminal_coverage=1.0))
    r = run_episode(env, "circ1", max_steps=12)
    p = [tuple(round(x, 6) for x in q) for q in r.path]
    assert p[0] == (0.0, 45.0, 150.0)
    assert p[1] == (0.0, 70.0, 150.0)        # up to the top ring
    assert p[3] == (0.0, 70.0, 100.0)        # moved in to 100
    assert p[4] == (45.0, 70.0, 100.0)       # circling
    r = run_episode(env, "circ2", max_steps=12)
    p = [tuple(round(x, 6) for x in q) for q in r.path]
    assert p[2] == (0.0, 45.0, 100.0) and p[9] == (315.0, 45.0, 100.0) and p[10] == (315.0, 20.0, 100.0)
    r = run_episode(env, "circ3", max_steps=4)
    p = [tuple(round(x, 6) for x in q) for q in r.path]
    assert p[1] == (0.0, 20.0, 150.0) and p[3] == (0.0, 20.0, 100.0)
    assert len(circular_plan("circ27", env)) == 27


def test_clamps_and_wraps(env):
    env.reset(seed=0)
    _, r, *_ , info = env.step(1)
    assert info["pose"][0] == 315.0                      # wraps below 0
    env.step(4)                                          # already at the farthest level
    assert env.pose.distance == 150.0
    env.step(2), env.step(2)
    assert env.pose.elevation_deg == 70.0                # clamped at the top level
    _, r, *_, info = env.step(2)
    assert info["distance_moved"] == 0.0 and r == pytest.approx(100 * info["delta_coverage_pct"] / 100 - 2.0)


def test_seeding_gives_identical_episodes():
    houses = ["BAT1_SETA_HOUSE3", "BAT1_SETB_HOUSE3", "BAT2_SETA_HOUSE1"]
    runs = []
    for _ in range(2):
        e = ScanEnv(houses=houses, config=EnvConfig(max_steps=6))
        obs, info = e.reset(seed=7)
        rng = np.random.Generator(np.random.PCG64(3))
        trace = [info["house"], obs.copy()]
        for _ in range(6):
            obs, r, *_ = e.step(int(rng.integers(6)))
            trace += [r, obs.copy()]
        runs.append(trace)
    assert runs[0][0] == runs[1][0]
    for a, b in zip(runs[0][1:], runs[1][1:], strict=False):
        assert np.array_equal(a, b)


def test_bad_actions_and_unknown_houses_give_clear_errors(tmp_path):
    e = ScanEnv(house=HOUSE, action_space="continuous")
    e.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        e.step(np.array([np.nan, 0, 0], dtype=np.float32))
    with pytest.raises(ValueError, match="out of range"):
        e.step(np.array([90, 0, 0], dtype=np.float32))
    d = ScanEnv(house=HOUSE)
    d.reset(seed=0)
    with pytest.raises(ValueError, match="integer 0..5"):
        d.step(7)
    with pytest.raises(ValueError, match="not a house id"):
        ScanEnv(house="BAT6_HOUSE44")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        ScanEnv(house=HOUSE, data_dir=str(tmp_path / "nope")).reset(seed=0)


def test_a_generated_dataset_scans_like_the_in_memory_house(small_dataset):
    root, _ = small_dataset
    a = ScanEnv(house="BAT6_SETA_HOUSE44", data_dir=str(root), config=EnvConfig(max_steps=5))
    b = ScanEnv(house="BAT6_SETA_HOUSE44", config=EnvConfig(max_steps=5))
    for e in (a, b):
        e.reset(seed=0)
        for act in (5, 5, 0, 0):
            e.step(act)
    assert a.coverage == pytest.approx(b.coverage, abs=0.005)
    assert a.coverage > 0.2


def test_the_bunny_is_a_target_too():
    from pathlib import Path

    from scanrl.targets import mesh_target

    bunny = Path(__file__).resolve().parents[2] / "assets" / "targets" / "stanford_bunny.ply"
    t = mesh_target(bunny)
    assert np.linalg.norm(t.vertices, axis=1).max() == pytest.approx(75.0)
    assert abs(t.vertices[:, 2].min()) < 1e-9 and len(t.gt_points) == 10_000
    e = ScanEnv(target=t, config=EnvConfig(azimuth_step_deg=22.5, terminal_coverage=0.9, ground=False))
    e.reset(seed=0)
    for a in (5, 5, 0, 0, 0, 0):
        e.step(a)
    assert 0.2 < e.coverage < 0.9


def test_the_rasteriser_and_the_ray_caster_give_the_same_episode():
    curves, frames = {}, {}
    for renderer in ("raster", "embree"):
        e = ScanEnv(house=HOUSE, config=single_house_config(levels=3, renderer=renderer))
        obs, _ = e.reset(seed=0)
        seen = [obs[0]]
        for a in circular_plan("circ3", e)[:8]:
            obs, *_ = e.step(a)
            seen.append(obs[0])
        curves[renderer], frames[renderer] = np.array(e.coverage_curve), np.stack(seen)
    assert curves["raster"][-1] > 0.5
    assert np.abs(curves["raster"] - curves["embree"]).max() < 0.002      # a fifth of a point
    assert (frames["raster"] != frames["embree"]).mean() < 1e-3
    with pytest.raises(ValueError, match="renderer"):
        ScanEnv(house=HOUSE, renderer="opengl")


def test_the_env_sees_houses_at_its_own_texture_density_from_memory_and_from_a_dataset(small_dataset):
    from scanrl.targets import house_target

    root, _ = small_dataset
    full = house_target("BAT6_SETA_HOUSE44", texels_per_m=50.0)
    env_mem = house_target("BAT6_SETA_HOUSE44", texels_per_m=12.5)
    env_disk = house_target("BAT6_SETA_HOUSE44", data_dir=root, texels_per_m=12.5)
    h_full, w_full = full.scene.texture.shape[:2]
    for t in (env_mem, env_disk):   # about a quarter a side: the dataset's is reduced 4x
        h, w = t.scene.texture.shape[:2]
        assert 0.2 < h / h_full < 0.3 and 0.2 < w / w_full < 0.3
    # the dataset's texture file, reduced, looks like the in-memory house painted at that density
    a = env_disk.scene.texture.astype(np.float64).mean(axis=(0, 1))
    b = env_mem.scene.texture.astype(np.float64).mean(axis=(0, 1))
    assert np.abs(a - b).max() < 12


def test_each_house_ends_at_its_own_batchs_terminal_coverage():
    cfg = EnvConfig(terminal_coverage=0.96, terminal_coverage_by_batch=((7, 0.5), (10, 0.87)))
    assert cfg.terminal_for("BAT7_SETC_HOUSE2") == 0.5 and cfg.terminal_for("BAT10_SETA_HOUSE1") == 0.87
    assert cfg.terminal_for("BAT1_SETA_HOUSE1") == 0.96 and cfg.terminal_for("bunny") == 0.96
    with pytest.raises(ValueError, match="terminal_coverage_by_batch takes"):
        EnvConfig(terminal_coverage_by_batch=((7, 1.5),)).validate()
    env = ScanEnv(houses=["BAT1_SETA_HOUSE3", "BAT7_SETC_HOUSE2"], config=cfg)
    _, info = env.reset(seed=0, options={"house": "BAT7_SETC_HOUSE2"})
    assert env.terminal_coverage == 0.5 and info["coverage"] < 0.5
    # in to the nearest distance, then around: past 50% well before 96%
    actions, terminated = iter([5, 5] + [0] * 8), False
    while not terminated:
        _, reward, terminated, truncated, info = env.step(next(actions))
        assert not truncated
    assert 0.5 < info["coverage"] < 0.96 and reward == env.cfg.terminal_bonus
    env.reset(options={"house": "BAT1_SETA_HOUSE3"})
    assert env.terminal_coverage == 0.96


def test_what_the_env_page_says_of_units_and_defaults_is_what_the_code_does():
    from pathlib import Path

    from scanrl.config import EnvConfig, single_house_config

    page = (Path(__file__).resolve().parents[2] / "docs" / "env.md").read_text()
    assert "1 unit = 1 cm" not in page   # a unit is no fixed length: the target is scaled to the sphere
    env = ScanEnv(house=HOUSE, target_store=None)
    _, info = env.reset(seed=0)
    t = env.target
    assert info["scale"] == t.scale and np.linalg.norm(t.vertices, axis=1).max() == pytest.approx(75.0)
    assert f"radius {EnvConfig().scene_radius:g}" in page
    levels = "/".join(f"{e:g}" for e in EnvConfig().elevation_levels_deg)
    single = "/".join(f"{e:g}" for e in single_house_config().elevation_levels_deg)
    assert f"elevation levels {levels}" in page and f"single-house ones, {single}" in page


def test_visit_flies_straight_to_a_pose_and_steps_there_as_an_action_would():
    from scanrl.poses import Pose

    a, b = ScanEnv(house="BAT1_SETA_HOUSE3"), ScanEnv(house="BAT1_SETA_HOUSE3")
    a.reset(seed=0)
    b.reset(seed=0)
    stepped = a.step(5)                                   # one distance level in
    visited = b.visit(Pose(a.pose.azimuth_deg, a.pose.elevation_deg, a.pose.distance))
    assert np.array_equal(stepped[0], visited[0]) and stepped[1:4] == visited[1:4]
    assert visited[4]["distance_moved"] == pytest.approx(25.0) and b.path[-1] == a.pose


def test_shapes_and_the_bunny_are_target_ids_stored_like_houses(tmp_path):
    """A shape id and ``stanford_bunny`` scan like a house: drawn by id, stored, and read back
    from the store to the same episode; an id of no known form says which forms there are."""
    from houses3k.shapes.shape import ShapeId, build_shape

    cfg = EnvConfig(max_steps=4)
    shape = ShapeId(0, 3).name
    curves = []
    for _ in range(2):   # built and stored, then read from the store
        e = ScanEnv(houses=[shape, "stanford_bunny"], config=cfg, target_store=str(tmp_path))
        got = []
        for h in (shape, "stanford_bunny"):
            e.reset(seed=0, options={"house": h})
            for a in (0, 0, 5):
                e.step(a)
            got.append(list(e.coverage_curve))
        curves.append(got)
    assert curves[0] == curves[1]
    assert len(list(tmp_path.glob(f"{shape}-*.npz"))) == 1 and len(list(tmp_path.glob("stanford_bunny-*.npz"))) == 1
    assert all(c[-1] > c[0] for c in curves[0])
    e = ScanEnv(house=shape, config=cfg, target_store=None)
    e.reset(seed=0)
    built = build_shape(ShapeId(0, 3))
    assert len(e.target.faces) == len(built.faces) and e.target.scene.texture is None
    assert np.linalg.norm(e.target.vertices, axis=1).max() == pytest.approx(cfg.scene_radius)
    painted = ScanEnv(house=f"{shape}_SETC", config=cfg, target_store=str(tmp_path))
    painted.reset(seed=0)
    assert painted.target.scene.texture is not None and len(painted.target.faces) == len(built.faces)
    assert not np.array_equal(painted.view()[0], e.view()[0])   # the same body, painted
    for bad in ("SHAPE_S0_7", "SHAPE_S0_0003_SETF", "bunny", "BAT6_HOUSE44"):
        with pytest.raises(ValueError, match=r"a shape \(SHAPE_S<seed>_<index>, textured \.\.\._SET<A-E>\) or "):
            ScanEnv(house=bad)
