"""Agent hot paths, each as a ratio against a reference measured in the same run:

1. one DQN gradient step (batch 32, double-DQN target, Adam) with the default strided
   extractor against the paper's stride-1 + max-pooling network;
2. greedy action selection through onnxruntime against the torch policy it was exported from;
3. training throughput (env steps per second) on BAT6_SETA_HOUSE44 at the default settings of
   ``scanrl train`` and at the paper's (one env, a gradient step per env step), against the env
   stepped alone with random actions;
4. the same over many houses, resets included (every house in the target store, a new house
   drawn each episode), against the env alone on those houses.

    python perf/agents.py [--steps 20] [--train-steps 600] [--houses 20]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from groundwork.machine import cpu_model
from scanrl.agents.off_policy import OffPolicyConfig


def grad_step_ms(extractor: str, steps: int) -> float:
    from stable_baselines3.common.vec_env import DummyVecEnv

    from scanrl.agents.runconfig import TrainConfig
    from scanrl.agents.train import build_model, make_env

    cfg = TrainConfig(extractor=extractor, off_policy=OffPolicyConfig(learning_starts=0), n_envs=1, processes=1)
    model = build_model(cfg, DummyVecEnv([lambda: make_env(cfg)]))
    model.learn(40)   # fills the replay buffer with real observations
    model.train(gradient_steps=2, batch_size=32)
    t = time.perf_counter()
    model.train(gradient_steps=steps, batch_size=32)
    return 1000 * (time.perf_counter() - t) / steps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20, help="gradient steps timed per network")
    ap.add_argument("--train-steps", type=int, default=2048, help="env steps of a training-throughput run")
    ap.add_argument("--houses", type=int, default=20, help="houses of the many-house run (geometry split, batch 1)")
    args = ap.parse_args()
    print(f"machine: {cpu_model()}, {torch.get_num_threads()} torch threads")
    torch.set_num_threads(torch.get_num_threads())
    nature = grad_step_ms("nature", args.steps)
    light = grad_step_ms("light", args.steps)
    paper = grad_step_ms("paper", max(3, args.steps // 4))
    print(f"DQN gradient step, batch 32: strided {nature:.1f} ms, light {light:.1f} ms, paper's network "
          f"{paper:.1f} ms -> strided is {paper / nature:.1f}x faster than the paper's, light {nature / light:.1f}x "
          "faster than strided")

    from stable_baselines3.common.vec_env import DummyVecEnv

    from scanrl.agents.onnx_export import export_onnx
    from scanrl.agents.policy_file import OnnxPolicy, SB3Policy
    from scanrl.agents.runconfig import TrainConfig
    from scanrl.agents.train import build_model, make_env

    cfg = TrainConfig(n_envs=1, processes=1)
    env = make_env(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        z = Path(tmp) / "p.zip"
        build_model(cfg, DummyVecEnv([lambda: env])).save(z)
        export_onnx(z, Path(tmp) / "p.onnx")
        onnx_pol, torch_pol = OnnxPolicy(Path(tmp) / "p.onnx", threads=1), SB3Policy(z)
        obs = np.random.Generator(np.random.PCG64(0)).integers(0, 256, (1, 6, 84, 84), dtype=np.uint8)
        timing = {}
        for name, pol in (("onnx", onnx_pol), ("torch", torch_pol)):
            for _ in range(5):
                pol.act(obs)
            t = time.perf_counter()
            for _ in range(200):
                pol.act(obs)
            timing[name] = 1000 * (time.perf_counter() - t) / 200
    print(f"greedy action, one observation: onnxruntime {timing['onnx']:.2f} ms, torch {timing['torch']:.2f} ms "
          f"-> {timing['torch'] / timing['onnx']:.1f}x")

    defaults = TrainConfig()
    print(f"default settings: {defaults.algo}, {defaults.n_envs} envs over {defaults.processes or 'all'} "
          f"process(es), extractor {defaults.extractor}" +
          (f", replay ratio {defaults.off_policy.replay_ratio:g}" if defaults.algo != "ppo" else ""))
    env_only = env_steps_per_s(make_env(cfg), args.train_steps)
    paper = training_steps_per_s(TrainConfig(n_envs=1, processes=1, off_policy=OffPolicyConfig(replay_ratio=1.0),
                                             extractor="nature", algo="dqn"), args.train_steps // 3)
    default = training_steps_per_s(defaults, args.train_steps)
    print(f"training, one house: default settings {default:.1f} env steps/s, the paper's (1 env, ratio 1) "
          f"{paper:.1f}, env alone {env_only:.1f} -> the default trains at {default / env_only:.2f}x the env's "
          f"speed (the paper's at {paper / env_only:.2f}x)")

    from benchmark.splits import load_split
    from scanrl.target_store import prepare

    houses = list(load_split("geometry", 1).train[:args.houses])
    prepare(houses, defaults.env, workers=0, progress=False)
    many = TrainConfig(houses=tuple(houses), env=replace(defaults.env, max_steps=50))
    env_many = env_steps_per_s(make_env(many), args.train_steps)   # a house drawn each episode
    default_many = training_steps_per_s(many, args.train_steps)
    print(f"training, {len(houses)} houses (stored targets, resets included): default {default_many:.1f} env steps/s, "
          f"env alone {env_many:.1f} -> {default_many / env_many:.2f}x")


def env_steps_per_s(env, steps: int) -> float:
    rng = np.random.Generator(np.random.PCG64(1))
    env.reset(seed=0)
    for _ in range(20):
        env.step(int(rng.integers(6)))
    t = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(int(rng.integers(6)))
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t)


def training_steps_per_s(cfg, steps: int) -> float:
    """Env steps per second of ``cfg``'s training, after a warm-up (the first update included)."""
    from scanrl.agents.train import build_model, make_vec_env

    cfg = replace(cfg, off_policy=replace(cfg.off_policy, learning_starts=50))
    venv = make_vec_env(cfg)
    venv.seed(0)
    model = build_model(cfg, venv)
    warm = cfg.n_envs * cfg.ppo.n_steps if cfg.algo == "ppo" else max(100, 4 * cfg.n_envs)
    model.learn(warm)
    t = time.perf_counter()
    n0 = model.num_timesteps
    model.learn(steps, reset_num_timesteps=False)
    sps = (model.num_timesteps - n0) / (time.perf_counter() - t)
    venv.close()
    return sps


if __name__ == "__main__":
    main()
