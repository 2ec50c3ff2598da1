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
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import tomllib
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from tqdm import tqdm

from groundwork.atomic import atomic_path, write_csv, write_text
from groundwork.executor import default_workers
from houses3k.version import GENERATOR_VERSION
from scanrl.agents import registry
from scanrl.agents.networks import extractor_class
from scanrl.agents.runconfig import TrainConfig, _build, config_to_toml
from scanrl.agents.vec_env import SB3VecEnv
from scanrl.baselines import run_episode
from scanrl.env import ScanEnv
from scanrl.limits import EVAL_STEPS
from scanrl.targets import BUNNY_PATH, env_settings, mesh_target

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
        target = mesh_target(path, **env_settings(e))
        return {"target": target, "config": e}
    ids = cfg.target_ids()
    return {"house": None if ids else cfg.house, "houses": ids or None,
            "data_dir": cfg.data_dir or None, "config": e, "target_store": cfg.store_dir()}


def make_env(cfg: TrainConfig) -> ScanEnv:
    """The single :class:`scanrl.env.ScanEnv` of a run (evaluation, the greedy check)."""
    return ScanEnv(**env_kwargs(cfg))


def make_vec_env(cfg: TrainConfig) -> SB3VecEnv:
    """The ``n_envs`` envs a run collects from, over ``processes`` processes (or Ray actors), as
    an SB3 VecEnv."""
    return SB3VecEnv(cfg.n_envs, processes=cfg.processes, collector=cfg.collector, ray_address=cfg.ray_address,
                     **env_kwargs(cfg))


def build_model(cfg: TrainConfig, venv):
    """A new model of ``cfg``'s algorithm over ``venv``, built by the algorithm's registered
    implementation (:mod:`scanrl.agents.registry`)."""
    policy_kwargs = {"features_extractor_class": extractor_class(cfg.extractor),
                     "features_extractor_kwargs": {"features_dim": cfg.features_dim}}
    # what every algorithm is given; an off-policy one adds cfg.off_policy.algorithm_kwargs(n_envs)
    common = dict(gamma=cfg.gamma, seed=cfg.seed, device="cpu", verbose=0)
    return cfg.algorithm.module().build(cfg, venv, policy_kwargs, common)


def algo_class(algo: str):
    """The stable-baselines3 class that trains (and loads) ``algo``."""
    return registry.get(algo).module().MODEL_CLASS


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
        with warnings.catch_warnings():   # a run of before wrote its config flat: nothing for the user to mend
            warnings.simplefilter("ignore", FutureWarning)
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


class _Progress(BaseCallback):
    """SB3's view of a :class:`TrainingRun`: one ``episodes.csv`` row per finished episode of
    any env, a checkpoint every ``checkpoint_every`` episodes, snapshots on the way; stops at
    the run's episodes or at its wall-time limit."""

    def __init__(self, run: TrainingRun, progress: bool):
        super().__init__()
        self.run = run
        cfg = run.cfg
        self.ep_reward = np.zeros(cfg.n_envs)
        self.ep_dist = np.zeros(cfg.n_envs)
        # a run stopped by wall time has no episode total to show
        # a run stopped by its wall time has no total to show; one stopped by env steps counts those
        if run.max_env_steps is not None:
            total, initial, unit = run.max_env_steps, run.start_steps, "step"
        else:
            total, initial, unit = (cfg.episodes if run.max_wall_s is None else None), len(run.rows), "ep"
        self.by_steps = run.max_env_steps is not None
        self.bar = tqdm(total=total, initial=initial, desc=f"train {cfg.name}", unit=unit, disable=not progress,
                        dynamic_ncols=True)

    def _on_step(self) -> bool:
        run, cfg = self.run, self.run.cfg
        infos, dones = self.locals["infos"], self.locals["dones"]
        self.ep_reward += np.asarray(self.locals["rewards"], dtype=np.float64)
        self.ep_dist += [float(info["distance_moved"]) for info in infos]
        for i in np.flatnonzero(dones):
            if len(run.rows) >= cfg.episodes:
                break
            info = infos[i]
            run.rows.append({"episode": len(run.rows) + 1, "reward": round(float(self.ep_reward[i]), 4),
                             "steps": info["step"], "coverage": round(info["coverage"], 6),
                             "distance": round(float(self.ep_dist[i]), 3),
                             "solved": int(info["coverage"] > cfg.env.terminal_for(info["house"])),
                             "timesteps": int(self.num_timesteps), "wall_s": round(run.wall(), 2)})
            self.ep_reward[i] = self.ep_dist[i] = 0.0
            if not self.by_steps:
                self.bar.update(1)
            self._show(run.rows[-1])
            if len(run.rows) % cfg.checkpoint_every == 0 or len(run.rows) >= cfg.episodes:
                run.checkpoint()
        if self.by_steps:
            self.bar.update(int(self.num_timesteps) - self.bar.n)
        wall = run.wall()
        if run.snapshot_every_s and wall >= run.snapshot_every_s * (len(run.snapshots) + 1):
            run.snapshot(wall)
        if run.max_wall_s is not None and wall >= run.max_wall_s:
            return False
        if run.max_env_steps is not None and self.num_timesteps >= run.max_env_steps:
            return False
        return len(run.rows) < cfg.episodes

    def _show(self, last: dict) -> None:
        sps = (self.num_timesteps - self.run.start_steps) / max(1e-9, time.perf_counter() - self.run.t0)
        noise = getattr(self.model, "action_noise", None)
        if noise is not None:
            explore = {"sigma": f"{noise.current_sigma():.2f}"}
        elif hasattr(self.model, "exploration_rate"):
            explore = {"eps": f"{self.model.exploration_rate:.2f}"}
        else:
            explore = {}
        self.bar.set_postfix(reward=f"{last['reward']:.0f}", cov=f"{100 * last['coverage']:.1f}%",
                             steps=last["steps"], **explore, sps=f"{sps:.0f}")


class TrainingRun:
    """One run of ``cfg`` in ``out/cfg.name``, step by step: :meth:`set_up` (the run directory,
    checked against the config and the generator), :meth:`resume` (the model from the
    checkpoint, or a new one), :meth:`learn`, :meth:`checkpoint` (with :meth:`keep_best`),
    :meth:`snapshot` and :meth:`finish`. :func:`train` runs them in that order.

    ``max_wall_s``: also stop once the run (all its invocations) has trained this many seconds.
    ``max_env_steps``: also stop once the model has taken this many env steps (all the envs
    together, all invocations): a budget that does not depend on the machine, so runs of several
    seeds, or of several people, compare. The count moves by ``n_envs`` a step, so the run stops
    at the first multiple of ``n_envs`` at or past it.
    ``snapshot_every_s``: every that many seconds of training, keep the model as
    ``snapshots/NN.zip``, listed with its env steps, episodes and wall seconds in
    ``snapshots.csv`` (a learning curve's points, evaluated afterwards)."""

    def __init__(self, cfg: TrainConfig, out: str | Path = "results/runs", max_wall_s: float | None = None,
                 snapshot_every_s: float | None = None, max_env_steps: int | None = None):
        cfg.validate()
        if max_env_steps is not None and max_env_steps <= 0:
            raise ValueError(f"max_env_steps must be > 0, got {max_env_steps}")
        self.cfg, self.max_wall_s, self.snapshot_every_s = cfg, max_wall_s, snapshot_every_s
        self.max_env_steps = max_env_steps
        self.run_dir = Path(out) / cfg.name
        self.ckpt = self.run_dir / "checkpoint"
        self.model = self.venv = self.eval_env = None
        self.rows: list[dict] = []
        self.snapshots: list[dict] = []
        self.state: dict | None = None
        self.best_return = float("-inf")
        self.saved_at = -1   # episodes at the last checkpoint (a second one at the same count is skipped)
        self.t0 = time.perf_counter()
        self.wall_before = 0.0
        self.start_steps = 0

    def wall(self) -> float:
        """Training wall seconds, all the run's invocations together."""
        return self.wall_before + time.perf_counter() - self.t0

    def set_up(self) -> RunResult | None:
        """Check and claim the run directory; a RunResult if the run is finished already."""
        cfg, run_dir = self.cfg, self.run_dir
        run_dir.mkdir(parents=True, exist_ok=True)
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
        write_text(old, config_to_toml(cfg))
        write_text(generator, GENERATOR_VERSION + "\n")
        done = read_episodes(run_dir / "episodes.csv")
        self.state = _read_state(self.ckpt)
        trained_s = _trained_seconds(self.state, done)
        out_of_time = self.max_wall_s is not None and trained_s >= self.max_wall_s
        stepped = int((self.state or {}).get("timesteps", 0))
        out_of_steps = self.max_env_steps is not None and stepped >= self.max_env_steps
        if (run_dir / "policy.zip").exists() and (len(done) >= cfg.episodes or out_of_time or out_of_steps):
            steps = stepped or (int(done[-1]["timesteps"]) if done else 0)
            return RunResult(run_dir, len(done), steps, 0.0, 0.0)
        self.wall_before = trained_s if self.state else 0.0
        return None

    def resume(self) -> None:
        """The envs, and the model: from the checkpoint (replay and algorithm state included)
        where there is one, else new."""
        cfg, state = self.cfg, self.state
        torch.set_num_threads(cfg.torch_threads or default_workers())
        self.venv = make_vec_env(cfg)
        self.venv.seed(cfg.seed)
        impl = cfg.algorithm.module()
        if state is not None:
            self.model = impl.MODEL_CLASS.load(self.ckpt / "model.zip", env=self.venv, device="cpu")
            if hasattr(self.model, "load_replay_buffer"):   # off-policy only: PPO's rollout restarts
                self.model.load_replay_buffer(self.ckpt / "replay.pkl")
            if isinstance(impl, registry.CheckpointingModule):
                impl.restore_state(self.model, state)
            self.rows = read_episodes(self.run_dir / "episodes.csv", state["episodes"])
            self.best_return = float(state.get("best_return", float("-inf")))
        else:
            self.model = build_model(cfg, self.venv)
        self.model.set_logger(configure(str(self.run_dir / "sb3"), ["csv", "tensorboard"]))
        if cfg.keep_best:
            self.eval_env = make_env(replace(cfg, env=replace(cfg.env, max_steps=EVAL_STEPS)))
        self.snapshots = read_episodes(self.run_dir / "snapshots.csv")
        self.t0 = time.perf_counter()
        self.start_steps = int(self.model.num_timesteps)

    def keep_best(self) -> None:
        """Run the greedy policy; keep it as ``best.zip`` if its return is the best so far, and
        log it in ``evals.csv``."""
        cfg, episodes = self.cfg, len(self.rows)
        houses = list(cfg.houses[:cfg.eval_houses]) or [None]
        ret, steps, cov = greedy_return(self.model, self.eval_env, houses)
        better = ret > self.best_return
        if better:
            self.best_return = ret
            with atomic_path(self.run_dir / "best.zip") as tmp:
                self.model.save(tmp)
        log = self.run_dir / "evals.csv"
        old = log.read_text() if log.exists() else ",".join(EVAL_FIELDS) + "\n"
        kept = [line for line in old.splitlines()[1:] if int(line.split(",")[0]) < episodes]
        row = f"{episodes},{ret:.4f},{steps:.2f},{cov:.6f},{int(better)}"
        write_text(log, "\n".join([",".join(EVAL_FIELDS), *kept, row]) + "\n")

    def checkpoint(self, evaluate: bool = True) -> None:
        """Save the model, its replay, the episodes and the state, each atomically (first the
        greedy check, with ``evaluate`` and ``keep_best``)."""
        if self.saved_at == len(self.rows):
            return
        self.saved_at = len(self.rows)
        if evaluate and self.eval_env is not None and self.rows:
            self.keep_best()
        model = self.model
        with atomic_path(self.ckpt / "model.zip") as tmp:
            model.save(tmp)
        if hasattr(model, "save_replay_buffer"):
            with atomic_path(self.ckpt / "replay.pkl") as tmp:
                model.save_replay_buffer(tmp)
        write_csv(self.run_dir / "episodes.csv", self.rows, EPISODE_FIELDS)
        impl = self.cfg.algorithm.module()
        extra = impl.checkpoint_state(model) if isinstance(impl, registry.CheckpointingModule) else {}
        state = {"episodes": len(self.rows), "timesteps": int(model.num_timesteps),
                 "noise_calls": None, **extra, "best_return": self.best_return, "wall_s": round(self.wall(), 2)}
        write_text(self.ckpt / "state.json", json.dumps(state))

    def snapshot(self, wall: float) -> None:
        """Keep the model as the next ``snapshots/NN.zip``, listed in ``snapshots.csv``."""
        k = len(self.snapshots) + 1
        with atomic_path(self.run_dir / "snapshots" / f"{k:02d}.zip") as tmp:
            self.model.save(tmp)
        self.snapshots.append({"snapshot": k, "timesteps": int(self.model.num_timesteps), "episodes": len(self.rows),
                               "wall_s": round(wall, 2), "path": f"snapshots/{k:02d}.zip"})
        write_csv(self.run_dir / "snapshots.csv", self.snapshots, SNAPSHOT_FIELDS)

    def learn(self, progress: bool = True) -> None:
        """Train until the episodes or the wall-time limit; on Ctrl-C or SIGTERM, checkpoint
        what was trained (the next run resumes there) and re-raise."""
        cb = _Progress(self, progress)
        # extending a finished run: the policy is republished at the end
        (self.run_dir / "policy.zip").unlink(missing_ok=True)
        try:
            with _sigterm_as_interrupt():
                spent = self.max_env_steps is not None and self.model.num_timesteps >= self.max_env_steps
                if len(self.rows) < self.cfg.episodes and not spent:
                    self.model.learn(total_timesteps=10**9, callback=cb, reset_num_timesteps=self.state is None,
                                     log_interval=10**9)
        except KeyboardInterrupt:
            self.checkpoint(evaluate=False)
            raise
        finally:
            cb.bar.close()
            self.venv.close()

    def finish(self) -> RunResult:
        """The last checkpoint and ``policy.zip``."""
        self.checkpoint()
        with atomic_path(self.run_dir / "policy.zip") as tmp:
            self.model.save(tmp)
        wall = time.perf_counter() - self.t0
        steps = int(self.model.num_timesteps)
        return RunResult(self.run_dir, len(self.rows), steps, wall, (steps - self.start_steps) / max(wall, 1e-9))


def train(cfg: TrainConfig, out: str | Path = "results/runs", progress: bool = True, max_wall_s: float | None = None,
          snapshot_every_s: float | None = None, max_env_steps: int | None = None) -> RunResult:
    """Train ``cfg`` into ``out/cfg.name``, resuming from its checkpoint if one exists (a
    :class:`TrainingRun`'s steps in order; its doc has the arguments)."""
    run = TrainingRun(cfg, out, max_wall_s=max_wall_s, snapshot_every_s=snapshot_every_s,
                      max_env_steps=max_env_steps)
    finished = run.set_up()
    if finished is not None:
        return finished
    run.resume()
    run.learn(progress)
    return run.finish()
