import numpy as np
import pytest

from scanrl.baselines import run_episode
from scanrl.config import EnvConfig, single_house_config
from scanrl.env import ScanEnv
from scanrl.vector.inprocess import ScanVecEnv

HOUSE = "BAT1_SETA_HOUSE3"


def test_undo_restores_the_grid_and_the_tracked_coverage():
    env = ScanEnv(house=HOUSE)
    env.reset(seed=0)
    env.step(5)
    tsdf, weight, cov = env.grid.tsdf.copy(), env.grid.weight.copy(), env.grid.tracked_coverage
    c = env.depth_camera
    _, depth = env.view()
    env.grid.integrate(depth * 0.98, env.camera_pose(), c.fx, c.fy, c.cx, c.cy)
    assert not np.array_equal(env.grid.tsdf, tsdf)
    env.grid.undo()
    assert np.array_equal(env.grid.tsdf, tsdf) and np.array_equal(env.grid.weight, weight)
    assert env.grid.tracked_coverage == cov


def test_oracle_beats_random_and_baselines_report_what_they_did():
    env = ScanEnv(house=HOUSE, config=single_house_config(levels=3, max_steps=15))
    oracle = run_episode(env, "oracle", max_steps=15)
    rand = run_episode(env, "random", max_steps=15, seed=3)
    assert oracle.final_coverage > rand.final_coverage
    assert len(oracle.coverage) == oracle.steps + 1 and len(oracle.path) == oracle.steps + 1
    from houses3k.render.camera import orbit_position

    p = np.array(oracle.path)
    positions = orbit_position(p[:, 0], p[:, 1], p[:, 2])
    assert oracle.distance == pytest.approx(np.linalg.norm(np.diff(positions, axis=0), axis=1).sum())


def test_infogain_planner_prefers_unseen_space():
    env = ScanEnv(house=HOUSE, config=EnvConfig(max_steps=12))
    r = run_episode(env, "infogain", max_steps=12)
    assert r.final_coverage > 0.5
    assert len(set(r.path)) > 6          # it moves around rather than dithering


def test_circular_plan_in_the_continuous_space_uses_the_largest_actions():
    env = ScanEnv(house=HOUSE, config=EnvConfig(action_space="continuous", max_steps=8, terminal_coverage=1.0))
    r = run_episode(env, "circ2", max_steps=4)
    assert [p[2] for p in r.path[:3]] == [150.0, 125.0, 100.0]
    assert r.path[3][0] == pytest.approx(45.0)


def test_vector_env_matches_single_envs():
    venv = ScanVecEnv(2, house=HOUSE, config=EnvConfig(max_steps=4))
    obs, info = venv.reset(seed=[0, 0])
    singles = [ScanEnv(house=HOUSE, config=EnvConfig(max_steps=4)) for _ in range(2)]
    s_obs = [e.reset(seed=0)[0] for e in singles]
    assert np.array_equal(obs[0], s_obs[0])
    for acts in ([5, 0], [0, 5], [2, 3]):
        obs, rew, term, trunc, info = venv.step(np.array(acts))
        for i, e in enumerate(singles):
            o, r, *_ = e.step(acts[i])
            assert np.array_equal(obs[i], o) and rew[i] == pytest.approx(r)
    obs, rew, term, trunc, info = venv.step(np.array([0, 0]))
    assert trunc.all()                       # max_steps 4
    obs, rew, term, trunc, info = venv.step(np.array([0, 0]))  # next-step autoreset
    assert (rew == 0).all() and (info["step"] == 0).all()


def test_sharded_vector_env_steps_like_the_in_process_one():
    from scanrl.vector.sharded import ShardedScanVecEnv

    cfg = EnvConfig(max_steps=3, terminal_coverage=1.0)
    local = ScanVecEnv(3, house=HOUSE, config=cfg)
    # a worker's shard of 2 envs, the caller's of 1
    sharded = ShardedScanVecEnv(3, processes=2, house=HOUSE, config=cfg)
    try:
        a_obs, _ = local.reset(seed=7)
        b_obs, _ = sharded.reset(seed=7)
        assert np.array_equal(a_obs, b_obs)
        rng = np.random.Generator(np.random.PCG64(1))
        for _ in range(5):  # through a truncation and the autoreset after it
            acts = rng.integers(0, 6, 3)
            a, b = local.step(acts), sharded.step(acts)
            for x, y in zip(a[:4], b[:4], strict=False):
                assert np.array_equal(x, y)
            assert np.array_equal(a[4]["coverage"], b[4]["coverage"])
        with pytest.raises(ValueError, match="discrete action must be an integer"):
            sharded.step(np.array([0, 9, 0]))  # the worker's own error, with its message
        with pytest.raises(ValueError, match="discrete action must be an integer"):
            sharded.step(np.array([0, 0, 9]))  # the caller's own shard's error
        # every reply of the failed steps was read: the next ones are this step's, not stale
        assert np.array_equal(local.reset(seed=3)[0], sharded.reset(seed=3)[0])
        acts = np.array([1, 2, 3])
        assert all(np.array_equal(x, y) for x, y in zip(local.step(acts)[:4], sharded.step(acts)[:4], strict=False))
    finally:
        sharded.close()
        local.close()
    assert all(not p.is_alive() for p in sharded._procs)


def test_cli_baseline_prints_and_plots(tmp_path, capsys):
    from scanrl.cli import main

    out = tmp_path / "circ.png"
    assert main(["baseline", "circ2", "circ3", "--house", HOUSE, "--max-steps", "10", "--plot", str(out)]) == 0
    text = capsys.readouterr().out
    assert "circ2" in text and "coverage per step" in text and out.stat().st_size > 10_000


def test_fewest_steps_bound_is_no_worse_than_any_circular_plan():
    from scanrl.bounds import fewest_steps

    cfg = single_house_config(levels=2, max_steps=30, terminal_coverage=0.8, depth_width=80, depth_height=60)
    env = ScanEnv(house=HOUSE, config=cfg)
    b = fewest_steps(env, max_steps=20, beam=500)
    assert b.steps is not None and len(b.actions) == b.steps
    assert b.best_short <= 0.8 < b.union_coverage
    # the replayed sequence really scans (fusion of several views differs a little from the union)
    assert abs(b.replayed_coverage - b.union_coverage) < 0.03
    for name in ("circ1", "circ2", "circ3"):
        r = run_episode(env, name, max_steps=30)
        assert r.solved and r.steps >= b.steps - 1


def test_info_has_the_same_keys_after_reset_as_after_a_step():
    env = ScanEnv(house=HOUSE, render_threads=1)
    assert env.render_threads == 1  # a constructor argument, not set afterwards
    _, first = env.reset(seed=0)
    _, _, _, _, later = env.step(0)
    assert set(first) == set(later)
    assert set(first["reward_terms"]) == set(later["reward_terms"]) and not any(first["reward_terms"].values())


def test_vector_infos_follow_gymnasiums_convention_whole():
    from scanrl.vector.sharded import ShardedScanVecEnv

    single = ScanEnv(house=HOUSE)
    _, one = single.reset(seed=0)
    cfg = EnvConfig(max_steps=2)
    for venv in (ScanVecEnv(3, house=HOUSE, config=cfg), ShardedScanVecEnv(3, processes=2, house=HOUSE, config=cfg)):
        try:
            _, info = venv.reset(seed=0)
            for k in one:  # every key of a single env's info
                assert f"_{k}" in info and info[f"_{k}"].all(), k
                assert isinstance(info[k], dict) or len(info[k]) == 3, k
            assert set(info["reward_terms"]) == {*one["reward_terms"], *(f"_{k}" for k in one["reward_terms"])}
            assert info["pose"].shape == (3, 3) and info["position"].shape == (3, 3)
            for _ in range(3):  # a truncation, then the autoreset step
                _, _, _, _, info = venv.step(np.array([0, 1, 5]))
            assert (info["step"] == 0).all() and info["_coverage"].all()
        finally:
            venv.close()
