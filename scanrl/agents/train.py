"""``scanrl train``: one seeded, resumable training run of a :class:`TrainConfig`.

A run directory ``OUT/NAME`` holds ``config.toml``, ``episodes.csv`` (one row per episode:
reward, steps, final coverage, distance, solved, env steps, wall seconds), SB3's ``progress.csv``
and TensorBoard logs under ``tb/``, a checkpoint (``checkpoint/``: model, replay buffer, state)
written atomically every ``checkpoint_every`` episodes and on Ctrl-C, and ``policy.zip`` when done.
With ``keep_best``, every checkpoint also runs the greedy policy (``evals.csv``) and keeps the
best so far as ``best.zip``: off-policy training can collapse late (DDPG does), and the policy
to use is the best one seen, not the last.
Rerunning the same command resumes from the checkpoint; a finished run is not redone.
"""
from __future__ import annotations

import contextlib
import csv
import dataclasses
import json
import signal
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import tomllib
from stable_baselines3 import PPO
from tqdm import tqdm

from houses3k.core.atomic import atomic_path, write_csv, write_text
from houses3k.core.executor import default_workers
from houses3k.core.version import GENERATOR_VERSION
from scanrl.agents.ddpg import PaperDDPG, annealed_ou_noise
from scanrl.agents.dqn import DoubleDQN
from scanrl.agents.networks import extractor_class
from scanrl.agents.runconfig import TrainConfig, _build, config_to_toml
from scanrl.agents.vec_env import SB3VecEnv
from scanrl.baselines import run_episode
from scanrl.env import ScanEnv
from scanrl.targets import BUNNY_PATH, mesh_target

EPISODE_FIELDS = ("episode", "reward", "steps", "coverage", "distance", "solved", "timesteps", "wall_s")
EVAL_FIELDS = ("episode", "greedy_return", "steps", "coverage", "best")
SNAPSHOT_FIELDS = ("snapshot", "timesteps", "episodes", "wall_s", "path")


def greedy_return(model, env, houses: list[str | None]) -> tuple[float, float, float]:
    """Mean (return, steps, final coverage) of the greedy policy over ``houses`` from the start pose."""
    def act(_env, obs):
        action, _ = model.predict(obs, deterministic=True)
        return int(action) if np.ndim(action) == 0 else action

    out = [run_episode(env, act, seed=0, house=house) for house in houses]
    return (float(np.mean([sum(r.rewards) for r in out])), float(np.mean([r.steps for r in out])),
            float(np.mean([r.final_coverage for r in out])))


def env_kwargs(cfg: TrainConfig) -> dict:
    """:class:`scanrl.env.ScanEnv`'s arguments for a run (house, houses or mesh target)."""
    e = cfg.env
    if cfg.target_mesh:
        path = BUNNY_PATH if cfg.target_mesh == "bunny" else Path(cfg.target_mesh)
        if not path.exists():
            raise FileNotFoundError(f"target mesh {path} does not exist")
        target = mesh_target(path, radius=e.scene_radius, tsdf=e.tsdf, threshold=e.coverage_threshold,
                             ground=e.ground)
        return {"target": target, "config": e}
    return {"house": None if cfg.houses else cfg.house, "houses": list(cfg.houses) or None,
            "data_dir": cfg.data_dir or None, "config": e, "target_store": cfg.store_dir()}


def make_env(cfg: TrainConfig) -> ScanEnv:
    """The single :class:`scanrl.env.ScanEnv` of a run (evaluation, the greedy check)."""
    return ScanEnv(**env_kwargs(cfg))


def make_vec_env(cfg: TrainConfig) -> SB3VecEnv:
    """The ``n_envs`` envs a run collects from, over ``processes`` processes, as an SB3 VecEnv."""
    return SB3VecEnv(cfg.n_envs, processes=cfg.processes, **env_kwargs(cfg))


def build_model(cfg: TrainConfig, venv):
    policy_kwargs = {"features_extractor_class": extractor_class(cfg.extractor),
                     "features_extractor_kwargs": {"features_dim": cfg.features_dim}}
    if cfg.algo == "ppo":
        # shared conv stack, then the policy logits and the value straight from its Dense layer
        policy_kwargs["net_arch"] = {"pi": [], "vf": []}
        return PPO("CnnPolicy", venv, learning_rate=cfg.ppo_learning_rate, n_steps=cfg.ppo_n_steps,
                   batch_size=cfg.ppo_minibatch, n_epochs=cfg.ppo_epochs, gamma=cfg.gamma,
                   gae_lambda=cfg.ppo_gae_lambda, clip_range=cfg.ppo_clip, ent_coef=cfg.ppo_ent_coef,
                   seed=cfg.seed, device="cpu", verbose=0, policy_kwargs=policy_kwargs)
    every, grad_steps = cfg.train_schedule()
    common = dict(buffer_size=cfg.buffer_size, batch_size=cfg.batch_size, learning_starts=cfg.learning_starts,
                  tau=cfg.tau, gamma=cfg.gamma, train_freq=(every, "step"), gradient_steps=grad_steps,
                  seed=cfg.seed, device="cpu", verbose=0, tensorboard_log=None,
                  # observations stored once (next = the following slot): 10,000 x 6x84x84 is 423 MB, not 847
                  optimize_memory_usage=True, replay_buffer_kwargs={"handle_timeout_termination": False})
    if cfg.algo == "dqn":
        policy_kwargs["net_arch"] = []   # Dense 256 in the extractor, then the 6 Q-values
        return DoubleDQN("CnnPolicy", venv, learning_rate=cfg.learning_rate, double=cfg.double, loss=cfg.loss,
                         exploration_initial_eps=cfg.epsilon_start, exploration_final_eps=cfg.epsilon_min,
                         epsilon_decay=cfg.epsilon_decay, max_grad_norm=10.0,
                         # a soft update every collection step (SB3 divides the interval by n_envs)
                         target_update_interval=cfg.n_envs,
                         policy_kwargs=policy_kwargs, **common)

    # actor: conv stack -> tanh (scaled to the range by SB3); critic: conv stack -> 256 -> [action] -> 128 -> 1
    policy_kwargs["net_arch"] = {"pi": [], "qf": [128]}
    noise = annealed_ou_noise(venv.num_envs, venv.action_space.shape[0], sigma=cfg.ou_sigma,
                              sigma_min=cfg.ou_sigma_min, theta=cfg.ou_theta, anneal_steps=cfg.ou_anneal_steps,
                              seed=cfg.seed)
    return PaperDDPG("CnnPolicy", venv, actor_lr=cfg.actor_lr, critic_lr=cfg.critic_lr, action_noise=noise,
                     policy_kwargs=policy_kwargs, **common)


def algo_class(algo: str):
    """The stable-baselines3 class that trains (and loads) ``algo``."""
    classes = {"dqn": DoubleDQN, "ppo": PPO, "ddpg": PaperDDPG}
    if algo not in classes:
        raise ValueError(f"unknown algorithm {algo!r} (known: {', '.join(classes)})")
    return classes[algo]


@dataclass
class RunResult:
    """What a finished run left: its directory, the episodes it trained, env steps, wall time
    (seconds, this invocation only) and env steps per second during training."""

    run_dir: Path
    episodes: int
    timesteps: int
    wall_s: float
    steps_per_s: float

    @property
    def policy(self) -> Path:
        return self.run_dir / "policy.zip"

    @property
    def best_policy(self) -> Path:
        """The best greedy policy seen at a checkpoint (``policy.zip`` if none was kept)."""
        best = self.run_dir / "best.zip"
        return best if best.exists() else self.policy


def _same_run(config_file: Path, cfg: TrainConfig) -> bool:
    """Whether the run in ``config_file``'s directory is ``cfg`` but for its episodes (which a
    rerun may raise, to extend it). Fields added since that run was made take their defaults."""

    try:
        old = _build(TrainConfig, tomllib.loads(config_file.read_text()), str(config_file))
    except (ValueError, tomllib.TOMLDecodeError):
        return False
    return dataclasses.replace(old, episodes=cfg.episodes) == cfg


def _read_state(ckpt: Path) -> dict | None:
    try:
        return json.loads((ckpt / "state.json").read_text())
    except FileNotFoundError:
        return None


def trained_seconds(run_dir: Path, episodes: list[dict] | None = None) -> float:
    """Training wall seconds of the run in ``run_dir``, all its invocations together (see
    :func:`_trained_seconds`); ``episodes``: the rows of its ``episodes.csv``, where the caller
    has read them already."""
    run_dir = Path(run_dir)
    if episodes is None:
        episodes = read_episodes(run_dir / "episodes.csv")
    return _trained_seconds(_read_state(run_dir / "checkpoint"), episodes)


def _trained_seconds(state: dict | None, done: list[dict]) -> float:
    """The checkpoint's count (a run stopped by its wall time trained past its last finished
    episode), else, for a checkpoint made before that count was kept, the wall seconds of its
    last episode among the ``done`` rows of ``episodes.csv``; 0 for none."""
    state = state or {}
    if "wall_s" in state:
        return float(state["wall_s"])
    done = done[:state.get("episodes")]
    return float(done[-1]["wall_s"]) if done else 0.0


def read_episodes(path: Path, keep: int | None = None) -> list[dict]:
    """The rows of a run's ``episodes.csv`` (the first ``keep`` of them), [] if there is none."""
    if not path.exists():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))[:keep]


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM raises KeyboardInterrupt while training, so a stop sent by a job scheduler or by
    ``kill`` checkpoints like Ctrl-C does (a job started in the background by a shell ignores
    Ctrl-C's SIGINT). Only the main thread can take signals; elsewhere nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    old = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def train(cfg: TrainConfig, out: str | Path = "results/runs", progress: bool = True, max_wall_s: float | None = None,
          snapshot_every_s: float | None = None) -> RunResult:
    """Train ``cfg`` into ``out/cfg.name``, resuming from its checkpoint if one exists.

    ``max_wall_s``: also stop once the run (all its invocations) has trained this many seconds.
    ``snapshot_every_s``: every that many seconds of training, keep the model as
    ``snapshots/NN.zip``, listed with its env steps, episodes and wall seconds in
    ``snapshots.csv`` (a learning curve's points, evaluated afterwards)."""
    # torch: heavy, loaded only where a policy is trained or run
    import torch
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import configure

    cfg.validate()
    run_dir = Path(out) / cfg.name
    ckpt = run_dir / "checkpoint"
    run_dir.mkdir(parents=True, exist_ok=True)
    cfg_text = config_to_toml(cfg)
    old = run_dir / "config.toml"
    if old.exists() and not _same_run(old, cfg):
        raise ValueError(f"{run_dir} holds a run of a different config: remove it or pick another name "
                         "(only episodes may change, to extend a run)")
    generator = run_dir / "generator_version"
    made_by = generator.read_text().strip() if generator.exists() else GENERATOR_VERSION
    if made_by != GENERATOR_VERSION:
        # the same config names the same houses, but another generator built them otherwise
        raise ValueError(f"{run_dir} holds a run on houses of generator {made_by}, not {GENERATOR_VERSION}: "
                         "remove it or pick another name")
    write_text(run_dir / "config.toml", cfg_text)
    write_text(generator, GENERATOR_VERSION + "\n")
    done = read_episodes(run_dir / "episodes.csv")
    state = _read_state(ckpt)
    trained_s = _trained_seconds(state, done)
    out_of_time = max_wall_s is not None and trained_s >= max_wall_s
    if (run_dir / "policy.zip").exists() and (len(done) >= cfg.episodes or out_of_time):
        steps = int(done[-1]["timesteps"]) if done else 0
        return RunResult(run_dir, len(done), steps, 0.0, 0.0)

    torch.set_num_threads(cfg.torch_threads or default_workers())
    venv = make_vec_env(cfg)
    venv.seed(cfg.seed)
    cls = algo_class(cfg.algo)
    if state is not None:
        model = cls.load(ckpt / "model.zip", env=venv, device="cpu")
        if hasattr(model, "load_replay_buffer"):   # off-policy only: PPO's rollout restarts
            model.load_replay_buffer(ckpt / "replay.pkl")
        if cfg.algo == "ddpg" and state.get("noise_calls") is not None:
            model.action_noise.calls = int(state["noise_calls"])
        rows = read_episodes(run_dir / "episodes.csv", state["episodes"])
    else:
        model = build_model(cfg, venv)
        rows = []
    model.set_logger(configure(str(run_dir / "sb3"), ["csv", "tensorboard"]))
    best_return = [float("-inf") if state is None else float(state.get("best_return", float("-inf")))]
    eval_env = None
    if cfg.keep_best:
        eval_env = make_env(replace(cfg, env=replace(cfg.env, max_steps=50)))
        eval_houses = list(cfg.houses[:cfg.eval_houses]) or [None]

    def evaluate_and_keep_best(episodes: int) -> None:
        ret, steps, cov = greedy_return(model, eval_env, eval_houses)
        better = ret > best_return[0]
        if better:
            best_return[0] = ret
            with atomic_path(run_dir / "best.zip") as tmp:
                model.save(tmp)
        old = (run_dir / "evals.csv").read_text() if (run_dir / "evals.csv").exists() else ",".join(EVAL_FIELDS) + "\n"
        kept = [line for line in old.splitlines()[1:] if int(line.split(",")[0]) < episodes]
        row = f"{episodes},{ret:.4f},{steps:.2f},{cov:.6f},{int(better)}"
        write_text(run_dir / "evals.csv", "\n".join([",".join(EVAL_FIELDS), *kept, row]) + "\n")

    saved_at = [-1]

    def checkpoint(done_rows: list[dict], evaluate: bool = True) -> None:
        if saved_at[0] == len(done_rows):
            return
        saved_at[0] = len(done_rows)
        if evaluate and eval_env is not None and done_rows:
            evaluate_and_keep_best(len(done_rows))
        with atomic_path(ckpt / "model.zip") as tmp:
            model.save(tmp)
        if hasattr(model, "save_replay_buffer"):
            with atomic_path(ckpt / "replay.pkl") as tmp:
                model.save_replay_buffer(tmp)
        write_csv(run_dir / "episodes.csv", done_rows, EPISODE_FIELDS)
        noise = getattr(model, "action_noise", None)
        write_text(ckpt / "state.json", json.dumps({"episodes": len(done_rows), "timesteps": int(model.num_timesteps),
                                                    "noise_calls": getattr(noise, "calls", None),
                                                    "best_return": best_return[0],
                                                    "wall_s": round(wall_before + time.perf_counter() - t0, 2)}))

    t0 = time.perf_counter()
    start_steps = int(model.num_timesteps)
    wall_before = trained_s if state else 0.0

    snapshots = read_episodes(run_dir / "snapshots.csv")

    def snapshot(wall: float) -> None:
        k = len(snapshots) + 1
        with atomic_path(run_dir / "snapshots" / f"{k:02d}.zip") as tmp:
            model.save(tmp)
        snapshots.append({"snapshot": k, "timesteps": int(model.num_timesteps), "episodes": len(rows),
                          "wall_s": round(wall, 2), "path": f"snapshots/{k:02d}.zip"})
        write_csv(run_dir / "snapshots.csv", snapshots, SNAPSHOT_FIELDS)

    class Progress(BaseCallback):
        """One episodes.csv row per finished episode of any env; stops at ``cfg.episodes``
        (or at ``max_wall_s``), keeping snapshots on the way."""

        def __init__(self):
            super().__init__()
            self.ep_reward = np.zeros(cfg.n_envs)
            self.ep_dist = np.zeros(cfg.n_envs)
            # a run stopped by wall time has no episode total to show
            self.bar = tqdm(total=cfg.episodes if max_wall_s is None else None, initial=len(rows),
                            desc=f"train {cfg.name}", unit="ep", disable=not progress, dynamic_ncols=True)

        def _on_step(self) -> bool:
            infos, dones = self.locals["infos"], self.locals["dones"]
            self.ep_reward += np.asarray(self.locals["rewards"], dtype=np.float64)
            self.ep_dist += [float(info["distance_moved"]) for info in infos]
            for i in np.flatnonzero(dones):
                if len(rows) >= cfg.episodes:
                    break
                info = infos[i]
                rows.append({"episode": len(rows) + 1, "reward": round(float(self.ep_reward[i]), 4),
                             "steps": info["step"], "coverage": round(info["coverage"], 6),
                             "distance": round(float(self.ep_dist[i]), 3),
                             "solved": int(info["coverage"] > cfg.env.terminal_for(info["house"])),
                             "timesteps": int(self.num_timesteps),
                             "wall_s": round(wall_before + time.perf_counter() - t0, 2)})
                self.ep_reward[i] = self.ep_dist[i] = 0.0
                self.bar.update(1)
                self._show(rows[-1])
                if len(rows) % cfg.checkpoint_every == 0 or len(rows) >= cfg.episodes:
                    checkpoint(rows)
            wall = wall_before + time.perf_counter() - t0
            if snapshot_every_s and wall >= snapshot_every_s * (len(snapshots) + 1):
                snapshot(wall)
            if max_wall_s is not None and wall >= max_wall_s:
                return False
            return len(rows) < cfg.episodes

        def _show(self, last: dict) -> None:
            sps = (self.num_timesteps - start_steps) / max(1e-9, time.perf_counter() - t0)
            noise = getattr(self.model, "action_noise", None)
            if noise is not None:
                explore = {"sigma": f"{noise.current_sigma():.2f}"}
            elif hasattr(self.model, "exploration_rate"):
                explore = {"eps": f"{self.model.exploration_rate:.2f}"}
            else:
                explore = {}
            self.bar.set_postfix(reward=f"{last['reward']:.0f}", cov=f"{100 * last['coverage']:.1f}%",
                                 steps=last["steps"], **explore, sps=f"{sps:.0f}")

    cb = Progress()
    (run_dir / "policy.zip").unlink(missing_ok=True)   # extending a finished run: the policy is republished at the end
    try:
        with _sigterm_as_interrupt():
            if len(rows) < cfg.episodes:
                model.learn(total_timesteps=10**9, callback=cb, reset_num_timesteps=state is None, log_interval=10**9)
    except KeyboardInterrupt:
        checkpoint(rows, evaluate=False)   # what was trained is kept; the next run resumes here
        cb.bar.close()
        raise
    finally:
        venv.close()
    cb.bar.close()
    checkpoint(rows)
    with atomic_path(run_dir / "policy.zip") as tmp:
        model.save(tmp)
    wall = time.perf_counter() - t0
    steps = int(model.num_timesteps)
    return RunResult(run_dir, len(rows), steps, wall, (steps - start_steps) / max(wall, 1e-9))
