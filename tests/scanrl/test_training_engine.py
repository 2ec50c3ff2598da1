"""The training engine: collection over n envs as an SB3 VecEnv (same-step autoreset, the same
transitions as SB3's one-env DummyVecEnv), the replay-ratio schedule, PPO beside DQN and DDPG,
stored targets equal to fresh builds, and clear errors for bad configs."""
from dataclasses import replace

import numpy as np
import pytest

from scanrl.agents.off_policy import OffPolicyConfig
from scanrl.agents.policy_file import PolicySpec
from scanrl.agents.ppo import PPOConfig
from scanrl.agents.runconfig import TrainConfig, load_config
from scanrl.config import EnvConfig
from scanrl.env import ScanEnv
from scanrl.target_store import TargetStore
from scanrl.vector import ScanVecEnv, ShardedScanVecEnv

SMALL = EnvConfig(max_steps=4, depth_width=80, depth_height=60)
HOUSES = ["BAT1_SETA_HOUSE3", "BAT6_SETA_HOUSE44"]


def test_one_env_collection_gives_the_transitions_of_sb3s_dummy_vec_env():
    from stable_baselines3.common.vec_env import DummyVecEnv

    from scanrl.agents.vec_env import SB3VecEnv

    ours = SB3VecEnv(1, houses=HOUSES, config=SMALL)
    ref = DummyVecEnv([lambda: ScanEnv(houses=HOUSES, config=SMALL)])
    ours.seed(7)
    ref.seed(7)
    assert np.array_equal(ours.reset(), ref.reset())
    assert ours.reset_infos[0]["house"] == ref.reset_infos[0]["house"]
    rng = np.random.Generator(np.random.PCG64(0))
    ends = 0
    for _ in range(14):   # three episodes end and autoreset on the way
        a = rng.integers(6, size=1)
        o1, r1, d1, i1 = ours.step(a)
        o2, r2, d2, i2 = ref.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(d1, d2)
        assert r1.dtype == r2.dtype
        for key in ("coverage", "step", "house", "distance_moved", "TimeLimit.truncated"):
            assert i1[0][key] == i2[0][key], key
        if d1[0]:
            ends += 1
            assert np.array_equal(i1[0]["terminal_observation"], i2[0]["terminal_observation"])
            assert ours.reset_infos[0]["house"] == ref.reset_infos[0]["house"]
    assert ends == 3
    ours.close()


def test_same_step_autoreset_keeps_the_final_step_and_shards_agree():
    kw = dict(houses=HOUSES, config=replace(SMALL, max_steps=3))
    local = ScanVecEnv(3, threads=1, autoreset_mode="same_step", **kw)
    sharded = ShardedScanVecEnv(3, processes=2, autoreset_mode="same_step", **kw)
    try:
        o1, _ = local.reset(seed=3)
        o2, _ = sharded.reset(seed=3)
        assert np.array_equal(o1, o2)
        for t in range(7):
            a = np.array([t % 6, (t + 2) % 6, (t + 4) % 6])
            o1, r1, te1, tr1, i1 = local.step(a)
            o2, r2, te2, tr2, i2 = sharded.step(a)
            assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(tr1, tr2)
            ended = te1 | tr1
            if ended.any():
                assert np.array_equal(i1["_final_obs"], ended) and np.array_equal(i2["_final_obs"], ended)
                for i in np.flatnonzero(ended):
                    assert np.array_equal(i1["final_obs"][i], i2["final_obs"][i])
                    assert i1["final_info"]["step"][i] == 3
                    assert i1["step"][i] == 0   # the observation is the new episode's first
            else:
                assert "final_obs" not in i1 and "final_obs" not in i2
    finally:
        local.close()
        sharded.close()


def test_replay_ratio_schedule():
    assert TrainConfig(n_envs=1, off_policy=OffPolicyConfig(replay_ratio=1.0)).train_schedule() == (1, 1)  # paper
    assert TrainConfig().train_schedule() == (1, 1)         # the default: 16 envs at 1/16
    assert TrainConfig(n_envs=8, off_policy=OffPolicyConfig(replay_ratio=1.0)).train_schedule() == (1, 8)
    assert TrainConfig(n_envs=8, off_policy=OffPolicyConfig(replay_ratio=0.125)).train_schedule() == (1, 1)
    assert TrainConfig(n_envs=8, off_policy=OffPolicyConfig(replay_ratio=1 / 32)).train_schedule() == (4, 1)
    assert TrainConfig(n_envs=1, off_policy=OffPolicyConfig(replay_ratio=0.25)).train_schedule() == (4, 1)


def test_bad_training_configs_give_clear_errors(tmp_path):
    cases = [(dict(algo="a2c"), "unknown algorithm algo = 'a2c'"),
             (dict(extractor="resnet"), "unknown network extractor = 'resnet'"),
             (dict(n_envs=0), "n_envs must be >= 1"),
             (dict(off_policy=OffPolicyConfig(replay_ratio=0.0)), "replay_ratio must be > 0"),
             (dict(algo="ppo", env=EnvConfig(action_space="continuous")), "ppo needs env.action_space"),
             (dict(target_mesh="bunny", processes=0), "processes = 1")]
    for fields, message in cases:
        with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
            TrainConfig(**fields).validate()
    bad = tmp_path / "bad.toml"
    bad.write_text('algo = "sac"\n')
    with pytest.raises(ValueError, match=r"bad.toml: unknown algorithm algo = 'sac' \(known: dqn, ppo, ddpg\)"):
        load_config(bad)
    from scanrl.agents.vec_env import SB3VecEnv

    with pytest.raises(ValueError, match="n_envs must be at least 1, got 0"):
        SB3VecEnv(0, house="BAT1_SETA_HOUSE3")


def test_a_stored_target_equals_a_fresh_build(tmp_path):
    house = "BAT1_SETA_HOUSE3"
    fresh = ScanEnv(house=house, config=SMALL)
    first = ScanEnv(house=house, config=SMALL, target_store=tmp_path)
    first.reset(seed=0)                       # builds and stores
    (stored,) = tmp_path.glob(f"{house}-*.npz")
    again = ScanEnv(house=house, config=SMALL, target_store=tmp_path)
    o_a, _ = again.reset(seed=0)              # reads it back
    o_f, _ = fresh.reset(seed=0)
    a, f = again.target, fresh.target
    for name in ("vertices", "faces", "gt_points"):
        assert np.array_equal(getattr(a, name), getattr(f, name)) and getattr(a, name).dtype == getattr(f, name).dtype
    for name in ("vertices", "faces", "uv", "texture", "face_material", "normals"):
        assert np.array_equal(getattr(a.scene, name), getattr(f.scene, name)), name
    assert a.scale == f.scale and a.scene.ground_size == f.scene.ground_size
    # the probe: its voxel table as built, and its point-major arrays derived back exactly
    for x, y in zip(a.probe.voxel_table(), f.probe.voxel_table(), strict=True):
        assert np.array_equal(x, y) and x.dtype == y.dtype
    assert np.array_equal(a.probe.index, f.probe.index) and np.array_equal(a.probe.owner, f.probe.owner)
    assert np.array_equal(o_a, o_f)
    for k in range(6):
        s_a, s_f = again.step(k % 6), fresh.step(k % 6)
        assert np.array_equal(s_a[0], s_f[0]) and s_a[1] == s_f[1] and s_a[4]["coverage"] == s_f[4]["coverage"]
    # another grid size or threshold is another entry; a damaged file is rebuilt, not trusted
    store = TargetStore(tmp_path)
    assert store.key(house, SMALL) != store.key(house, replace(SMALL, coverage_threshold=3.0))
    stored.write_bytes(b"not an npz")
    rebuilt = ScanEnv(house=house, config=SMALL, target_store=tmp_path)
    assert np.array_equal(rebuilt.reset(seed=0)[0], o_f)


def test_multi_env_training_logs_every_episode_and_ppo_exports(tmp_path):
    from scanrl.agents.onnx_export import export_onnx
    from scanrl.agents.policy_file import SB3Policy, load_policy
    from scanrl.agents.train import read_episodes, train

    env = replace(SMALL, max_steps=5)
    dqn = TrainConfig(name="dqn3", houses=tuple(HOUSES), n_envs=3, replay_ratio=0.5, episodes=7, learning_starts=8,
                      buffer_size=500, keep_best=False, checkpoint_every=3, env=env)
    r = train(dqn, out=tmp_path, progress=False)
    rows = read_episodes(r.run_dir / "episodes.csv")
    assert [int(x["episode"]) for x in rows] == list(range(1, 8))
    assert all(int(x["steps"]) == 5 for x in rows)
    assert r.timesteps >= 7 * 5 and r.timesteps % 3 == 0     # three envs step together

    ppo = TrainConfig(name="ppo2", algo="ppo", houses=tuple(HOUSES), n_envs=2, episodes=4,
                      ppo=PPOConfig(n_steps=8, minibatch=8, epochs=1), keep_best=False, extractor="light", env=env)
    rp = train(ppo, out=tmp_path, progress=False)
    assert rp.episodes == 4 and rp.policy.exists()
    onnx_path = tmp_path / "ppo.onnx"
    assert export_onnx(rp.policy, onnx_path) < 1e-4
    pol = load_policy(onnx_path)
    assert pol.spec.kind == "discrete" and pol.spec.n_actions == 6
    obs = np.random.Generator(np.random.PCG64(2)).integers(0, 256, (4, 6, 84, 84), dtype=np.uint8)
    assert np.array_equal(pol.act(obs), SB3Policy(rp.policy).act(obs))


class ObsHashPolicy:
    """A deterministic policy that moves: the action is a function of the observation alone."""

    path = "obs-hash"
    spec = PolicySpec("discrete", (6, 84, 84), n_actions=6)

    def act(self, obs):
        return (obs.astype(np.int64).sum(axis=(1, 2, 3)) // 7) % 6


def test_batched_evaluation_gives_the_episodes_of_one_house_at_a_time():
    from scanrl.agents.evaluate import evaluate_batched, policy_callable
    from scanrl.baselines import run_episode

    cfg = TrainConfig(env=replace(SMALL, max_steps=6))
    policy = ObsHashPolicy()
    houses = [HOUSES[0], HOUSES[1], HOUSES[0], HOUSES[1], HOUSES[1]]
    env = ScanEnv(houses=HOUSES, config=cfg.env)
    one_by_one, recon = [], []
    for i, house in enumerate(houses):
        one_by_one.append(run_episode(env, policy_callable(policy), max_steps=6, seed=3 + i, house=house))
        recon.append(env.reconstruction_points())
    calls = []
    act = policy.act
    policy.act = lambda obs: calls.append(len(obs)) or act(obs)
    batched = evaluate_batched(policy, houses, n_envs=3, max_steps=6, seed=3, config=cfg.env,
                               finish=lambda e, r: e.reconstruction_points())
    assert max(calls) == 3 and len(calls) < sum(r.steps for r in one_by_one)   # one call a round, on a batch
    for a, (b, points), ref in zip(one_by_one, batched, recon, strict=True):
        assert (a.house, a.steps, a.solved, a.path) == (b.house, b.steps, b.solved, b.path)
        assert a.coverage == b.coverage and a.rewards == b.rewards
        assert np.array_equal(points, ref)   # finish() saw the episode's own reconstruction
    assert len({len(r) for r in recon}) > 1
    with pytest.raises(ValueError, match="n_envs must be at least 1"):
        evaluate_batched(policy, houses, n_envs=0, config=cfg.env)


def test_prepare_builds_each_house_once(tmp_path):
    from scanrl.target_store import prepare

    assert prepare(HOUSES, SMALL, root=tmp_path, workers=1, progress=False) == 2
    assert len(list(tmp_path.glob("*.npz"))) == 2
    assert prepare(HOUSES, replace(SMALL, max_steps=50), root=tmp_path, workers=1, progress=False) == 0


def test_ddpg_over_n_envs_explores_each_env_with_its_own_noise(tmp_path):
    from scanrl.agents.ddpg import VectorOUNoise, annealed_ou_noise
    from scanrl.agents.train import read_episodes, train

    noise = annealed_ou_noise(3, 3, seed=5, anneal_steps=30)
    assert isinstance(noise, VectorOUNoise)
    draws = np.stack([noise() for _ in range(4)])
    assert draws.shape == (4, 3, 3) and not np.allclose(draws[:, 0], draws[:, 1])
    assert noise.current_sigma() == pytest.approx(1.0 + (0.1 - 1.0) * 12 / 30)   # 4 calls x 3 env steps
    cfg = TrainConfig(name="ddpg3", algo="ddpg", n_envs=3, processes=1, episodes=4, learning_starts=6,
                      buffer_size=300, keep_best=True, checkpoint_every=2, extractor="light",
                      env=replace(SMALL, action_space="continuous"))
    r = train(cfg, out=tmp_path, progress=False)
    assert len(read_episodes(r.run_dir / "episodes.csv")) == 4 and r.policy.exists()
    again = train(replace(cfg, episodes=6), out=tmp_path, progress=False)    # resumed, noise state included
    assert again.episodes == 6


def test_a_store_filled_by_other_code_is_not_read(tmp_path, monkeypatch):
    import scanrl.target_store as ts

    store = TargetStore(tmp_path)
    key = store.key("BAT1_SETA_HOUSE3", SMALL)
    assert key == store.key("BAT1_SETA_HOUSE3", SMALL)
    monkeypatch.setattr(ts, "code_digest", lambda: "the code of another checkout")
    assert store.key("BAT1_SETA_HOUSE3", SMALL) != key
    # the digest covers the generator's modules and vocabulary and scanrl's target code
    monkeypatch.undo()
    names = {p for pkg, parts in ts.TARGET_CODE for p in parts}
    assert {"design", "texture", "modules", "targets.py", "recon"} <= names
    assert len(ts.code_digest()) == 64
