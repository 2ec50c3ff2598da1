"""Agent hot paths, each as a ratio against a reference measured in the same run:

1. one DQN gradient step (batch 32, double-DQN target, Adam) with the default strided
   extractor against the paper's stride-1 + max-pooling network;
2. greedy action selection through onnxruntime against the torch policy it was exported from;
3. training throughput (env steps per second, one gradient step per env step) on
   BAT6_SETA_HOUSE44, against the env stepped alone with random actions.

    python perf/agents.py [--steps 20] [--train-steps 300]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch


def grad_step_ms(extractor: str, steps: int) -> float:
    from stable_baselines3.common.vec_env import DummyVecEnv

    from scanrl.agents.runconfig import TrainConfig
    from scanrl.agents.train import build_model, make_env

    cfg = TrainConfig(extractor=extractor, learning_starts=0)
    model = build_model(cfg, DummyVecEnv([lambda: make_env(cfg)]))
    model.learn(40)   # fills the replay buffer with real observations
    model.train(gradient_steps=2, batch_size=32)
    t = time.perf_counter()
    model.train(gradient_steps=steps, batch_size=32)
    return 1000 * (time.perf_counter() - t) / steps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20, help="gradient steps timed per network")
    ap.add_argument("--train-steps", type=int, default=300, help="env steps of the training-throughput run")
    args = ap.parse_args()
    torch.set_num_threads(torch.get_num_threads())
    nature = grad_step_ms("nature", args.steps)
    paper = grad_step_ms("paper", max(3, args.steps // 4))
    print(f"DQN gradient step, batch 32: strided {nature:.1f} ms, paper's network {paper:.1f} ms "
          f"-> strided is {paper / nature:.1f}x faster")

    from stable_baselines3.common.vec_env import DummyVecEnv

    from scanrl.agents.onnx_export import export_onnx
    from scanrl.agents.policy_file import OnnxPolicy, SB3Policy
    from scanrl.agents.runconfig import TrainConfig
    from scanrl.agents.train import build_model, make_env

    cfg = TrainConfig()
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

    rng = np.random.Generator(np.random.PCG64(1))
    env.reset(seed=0)
    t = time.perf_counter()
    for _ in range(args.train_steps):
        _, _, term, trunc, _ = env.step(int(rng.integers(6)))
        if term or trunc:
            env.reset()
    env_only = args.train_steps / (time.perf_counter() - t)
    model = build_model(TrainConfig(learning_starts=50), DummyVecEnv([lambda: env]))
    model.learn(60)
    t = time.perf_counter()
    model.learn(args.train_steps, reset_num_timesteps=False)
    training = args.train_steps / (time.perf_counter() - t)
    print(f"training: {training:.1f} env steps/s with a gradient step each, env alone {env_only:.1f} steps/s "
          f"-> training runs at {training / env_only:.2f}x the env's speed")


if __name__ == "__main__":
    main()
