"""Collection on Ray: the vector env's shards as Ray actors (a local Ray instance stands in for a
cluster, as in the other Ray tests) give the episodes of one process, and training on them the
weights of training in one process."""
import hashlib
from dataclasses import replace

import numpy as np
import pytest

from scanrl.agents.runconfig import TrainConfig
from scanrl.config import EnvConfig
from scanrl.vector import RayScanVecEnv, ScanVecEnv

HOUSES = ["BAT1_SETA_HOUSE3", "BAT6_SETA_HOUSE44"]
SMALL = EnvConfig(max_steps=3, depth_width=80, depth_height=60, terminal_coverage=1.0)


@pytest.fixture(scope="module")
def ray_local():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_ray_actors_step_like_one_process(ray_local):
    kw = dict(houses=HOUSES, config=SMALL, autoreset_mode="same_step")
    local = ScanVecEnv(3, threads=1, **kw)
    # two actors: shards of 2 envs and 1
    on_ray = RayScanVecEnv(3, actors=2, **kw)
    try:
        assert np.array_equal(local.reset(seed=4)[0], on_ray.reset(seed=4)[0])
        rng = np.random.Generator(np.random.PCG64(2))
        ends = 0
        for _ in range(7):   # through truncations and the autoresets in them
            acts = rng.integers(0, 6, 3)
            a, b = local.step(acts), on_ray.step(acts)
            for x, y in zip(a[:4], b[:4], strict=True):
                assert np.array_equal(x, y)
            assert np.array_equal(a[4]["coverage"], b[4]["coverage"])
            assert list(a[4]["house"]) == list(b[4]["house"])
            if "final_obs" in a[4]:
                ends += 1
                assert np.array_equal(a[4]["_final_obs"], b[4]["_final_obs"])
                for i in np.flatnonzero(a[4]["_final_obs"]):
                    assert np.array_equal(a[4]["final_obs"][i], b[4]["final_obs"][i])
        assert ends >= 2
        with pytest.raises(ValueError, match="discrete action must be an integer"):
            on_ray.step(np.array([0, 9, 0]))   # an actor's own error, as its type
        # every reply of the failed step was read: the next step is this one's
        assert np.array_equal(local.reset(seed=1)[0], on_ray.reset(seed=1)[0])
    finally:
        on_ray.close()
        local.close()


def test_a_bad_env_argument_fails_in_the_callers_process(ray_local):
    with pytest.raises(ValueError, match="batch must be 1..12, got 99"):
        RayScanVecEnv(2, actors=2, house="BAT99_SETA_HOUSE1", config=SMALL)


def test_training_on_ray_actors_gives_the_weights_of_one_process(ray_local, tmp_path):
    from scanrl.agents.off_policy import OffPolicyConfig
    from scanrl.agents.train import train

    cfg = TrainConfig(name="here", n_envs=2, processes=1, episodes=4, houses=tuple(HOUSES), extractor="light",
                      keep_best=False, torch_threads=1, target_store="none",
                      off_policy=OffPolicyConfig(learning_starts=4, buffer_size=200, batch_size=4), env=SMALL)
    here = train(cfg, out=tmp_path, progress=False)
    there = train(replace(cfg, name="ray", processes=2, collector="ray"), out=tmp_path, progress=False)
    assert (there.run_dir / "config.toml").read_text().count('collector = "ray"') == 1
    digest = [hashlib.sha256(r.policy.read_bytes()).hexdigest() for r in (here, there)]
    assert here.timesteps == there.timesteps > 4

    import torch

    from scanrl.agents.train import algo_class

    a, b = (algo_class("dqn").load(r.policy, device="cpu").policy.state_dict() for r in (here, there))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a), digest


def test_collection_on_ray_without_ray_says_how_to_install_it(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_ray(name, *a, **k):
        if name == "ray" or name.startswith("ray."):
            raise ImportError("No module named 'ray'")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(ImportError, match=r"pip install 'houses3k\[ray\]'"):
        RayScanVecEnv(2, actors=2, house=HOUSES[0], config=SMALL)
