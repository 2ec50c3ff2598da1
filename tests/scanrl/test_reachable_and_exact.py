"""The reachable surface (scanrl.visibility) and the exact ceiling (scanrl.bounds.exact, .cover)."""
import numpy as np
import pytest
import trimesh

from houses3k.mesh.groundtruth import sample_surface
from scanrl.bounds import exact_fewest, fewest_steps
from scanrl.bounds.cover import fewest_views, fewest_views_milp
from scanrl.bounds.exact import count_needed
from scanrl.config import EnvConfig
from scanrl.env import ScanEnv
from scanrl.targets import make_target
from scanrl.visibility import pose_set, reachable_points

RIM = 10.0          # the box's top (m)
SIDE = 0.25         # the pit's width (m)


def _target(mesh: trimesh.Trimesh, n_points: int = 20_000):
    v, f = np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces)
    tri = v[f]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    areas = 0.5 * np.linalg.norm(nrm, axis=1)
    normals = nrm / np.maximum(2 * areas[:, None], 1e-30)
    pts, _, _ = sample_surface(v, f, normals, areas, n_points, np.random.default_rng(7))
    return make_target("box", v, f, pts), pts


def _box(pit: bool):
    box = trimesh.creation.box((10, 10, RIM))
    box.apply_translation((0, 0, RIM / 2))
    if not pit:
        return box
    hole = trimesh.creation.box((SIDE, SIDE, 9.0))
    hole.apply_translation((0, 0, RIM - 4.5 + 0.01))   # open at the top, 9 m deep
    return trimesh.boolean.difference([box, hole], engine="manifold")


def test_every_outside_point_of_a_box_is_reachable():
    target, _ = _target(_box(pit=False), 5000)
    assert reachable_points(target, EnvConfig()).all()


def test_a_deep_pit_is_the_unreachable_surface_and_its_share_is_its_area():
    target, pts = _target(_box(pit=True))
    reach = reachable_points(target, EnvConfig())
    in_pit = (np.abs(pts[:, 0]) < SIDE / 2 + 1e-6) & (np.abs(pts[:, 1]) < SIDE / 2 + 1e-6) & (pts[:, 2] < RIM - 1e-6)
    deep = in_pit & (pts[:, 2] < RIM - 1.5)        # more than 1.5 m (6 widths) under the rim
    assert deep.sum() > 50
    assert not reach[deep].any()                   # its floor and deep walls: no pose sees them
    assert reach[~in_pit].all()                    # everything outside it: some pose sees
    # so the unreachable share is the pit's area below its lit rim, within the rim's strip
    assert deep.mean() <= 1 - reach.mean() <= in_pit.mean()


def test_the_pose_set_is_the_discrete_grid():
    cfg = EnvConfig()
    poses = pose_set(cfg)
    assert len(poses) == 8 * 3 * 3 and len(set(poses)) == len(poses)
    with pytest.raises(ValueError, match="does not divide 360"):
        pose_set(EnvConfig(azimuth_step_deg=50.0))


def test_count_needed_is_the_envs_strict_goal():
    for goal, n in ((0.87, 10_000), (0.96, 9_999), (0.5, 3), (0.0, 10), (1.0, 7)):
        c = count_needed(goal, n)
        assert (c / n > goal or c > n) and (c == 0 or (c - 1) / n <= goal)


def test_path_free_bound_agrees_with_the_integer_program():
    rng = np.random.default_rng(3)
    for _ in range(4):
        masks = rng.random((24, 400)) < rng.uniform(0.05, 0.3, size=(24, 1))
        need = int(masks.any(axis=0).sum() * rng.uniform(0.6, 0.95))
        assert fewest_views(masks, need, 5) == fewest_views_milp(masks, need, 5)
    masks = np.eye(6, dtype=bool).repeat(10, axis=1)   # six disjoint views of 10 points each
    assert fewest_views(masks, 35, 0) == (4, True)
    assert fewest_views(masks, 61, 0) == (None, True)


@pytest.mark.slow
def test_exact_search_finds_a_shorter_sequence_than_the_beam_and_it_replays():
    # on this geometry-track house (goal 0.87) the beam search, however wide, needs 7 steps: the
    # union of 6 views ties the goal, and their fusion passes it
    env = ScanEnv(house="BAT10_SETA_HOUSE12", target_store=None, terminal_coverage=0.87)
    beam = fewest_steps(env, beam=300)
    exact = exact_fewest(env, beam=1)
    assert exact.proven and exact.upper == exact.lower < beam.steps
    assert len(exact.actions) == exact.upper and exact.path_free_views <= exact.upper + 1
    env.reset(seed=0)
    for a in exact.actions:
        *_, terminated, _, _ = env.step(a)
    assert terminated and env.coverage == exact.replayed_coverage > 0.87
    # and no sequence one step shorter comes within the margin of the goal, which a beam of 1
    # missing the optimum would not show
    short = exact_fewest(env, max_steps=exact.upper - 1, beam=1)
    assert short.upper is None and short.lower == exact.upper and short.search_complete


def test_coverage_reachable_is_reported_beside_all_of_it():
    env = ScanEnv(house="BAT1_SETA_HOUSE3", target_store=None, report_reachable=True)
    _, info = env.reset(seed=0)
    reach = env.reachable()
    assert 0.8 < reach.mean() <= 1.0
    for a in (5, 5, 0, 0):
        _, _, _, _, info = env.step(a)
    covered = env.grid.covered_points()
    assert info["coverage"] == pytest.approx(covered.mean())
    assert info["coverage_reachable"] == pytest.approx(covered[reach].sum() / reach.sum())
    assert info["coverage_reachable"] > info["coverage"] * 0.99
