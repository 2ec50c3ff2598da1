"""Scoring a player (a baseline by name, or a policy file) on a list of houses, in parallel.

Houses are split into chunks, one task each, run by :func:`groundwork.executor.run_tasks` (local
processes over all cores by default); each chunk builds its own environment. Episode ``i`` of the
list uses seed ``protocol.eval_seed + i`` whichever process runs it, so scores do not depend on
the number of workers.
"""
from __future__ import annotations

from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from benchmark.protocol import Protocol
from benchmark.scoring.metrics import score_episode
from groundwork.executor import run_tasks
from scanrl.agents.evaluate import evaluate_batched
from scanrl.agents.policy_card import policy_sensor
from scanrl.agents.policy_file import check_compatible, load_policy, policy_digest  # noqa: F401 (re-exported)
from scanrl.baselines import run_episode
from scanrl.config import EnvConfig, default_store_dir
from scanrl.env import ScanEnv
from scanrl.recon.tsdf import TSDFConfig

BASELINE_PLAYERS = ("circ27", "random", "infogain", "oracle", "circ1", "circ2", "circ3")


def player_sensor(player: str, sensor: str | None = None) -> str | None:
    """The sensor ``player`` is scored through: None for a baseline (it sees no frames), else
    ``sensor``, else the one its card declares (:func:`scanrl.agents.policy_card.policy_sensor`)."""
    return None if player in BASELINE_PLAYERS else (sensor or policy_sensor(player))


def _eval_chunk(players: tuple[str, ...], houses: list[str], first_index: int, env_cfg: dict, horizon: int,
                seed: int, data_dir: str | None, sensor: str | None = None) -> dict[str, list[dict]]:
    """Every player on every house of the chunk: the baselines house by house, a policy on all
    the chunk's houses at once (:func:`scanrl.agents.evaluate.evaluate_batched`); a house is
    built once, then read from the target store."""
    if any(Path(p).suffix == ".zip" for p in players):
        # torch: heavy, loaded only where an SB3 policy is run
        import torch

        torch.set_num_threads(1)   # one process a core: threads inside would oversubscribe
    tsdf = TSDFConfig(**env_cfg.pop("tsdf"))
    cfg = EnvConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in env_cfg.items()}, tsdf=tsdf)
    store = default_store_dir()
    env = ScanEnv(houses=houses, data_dir=data_dir, config=cfg, target_store=store)
    rows: dict[str, list[dict]] = {p: [] for p in players}
    for player in players:
        if player in BASELINE_PLAYERS:
            continue
        # a policy scans the chunk's houses side by side, called once a round on their batch,
        # through ``sensor``, else the one its card declares (the track fixes everything else)
        loaded = load_policy(player)
        check_compatible(loaded, env)
        pcfg = replace(cfg, sensor=player_sensor(player, sensor))
        scored = evaluate_batched(
            loaded, houses, n_envs=len(houses), max_steps=cfg.max_steps, seed=seed + first_index,
            name=Path(player).name, threads=1, data_dir=data_dir, config=pcfg, target_store=store,
            finish=lambda e, r: score_episode(r, e.reconstruction_points(), e.target.gt_points, e.target.scale,
                                              horizon))
        rows[player] = [{"index": first_index + k, **s.as_row()} for k, (_, s) in enumerate(scored)]
    for k, house in enumerate(houses):
        for player in players:
            if player not in BASELINE_PLAYERS:
                continue
            r = run_episode(env, player, max_steps=cfg.max_steps, seed=seed + first_index + k, house=house)
            s = score_episode(r, env.reconstruction_points(), env.target.gt_points, env.target.scale, horizon)
            rows[player].append({"index": first_index + k, **s.as_row()})
    return rows


def evaluate_players(players: list[str], houses: list[str], env_cfg: EnvConfig, protocol: Protocol = Protocol(),
                     data_dir: str | None = None, workers: int = 0, progress: bool = True, desc: str = "",
                     chunk: int = 5, executor: str = "local", ray_address: str | None = None,
                     sensor: str | None = None) -> dict[str, list[dict]]:
    """Score each of ``players`` (baseline names or policy files) once on each of ``houses``;
    per player, rows in the order of ``houses``. A policy sees through ``sensor``, else the
    sensor its card declares (:func:`scanrl.agents.policy_card.policy_sensor`)."""

    for player in players:
        if player not in BASELINE_PLAYERS and not Path(player).is_file():
            raise FileNotFoundError(f"{player}: not a baseline ({', '.join(BASELINE_PLAYERS)}) nor a policy file")
    tasks = [(tuple(players), houses[i:i + chunk], i, asdict(env_cfg), protocol.horizon, protocol.eval_seed, data_dir,
              sensor)
             for i in range(0, len(houses), chunk)]
    rows: dict[str, list[dict]] = {p: [] for p in players}
    with tqdm(total=len(houses), desc=desc or "eval", unit="house", disable=not progress, dynamic_ncols=True) as bar:
        for task, out in run_tasks(_eval_chunk, tasks, workers, executor, ray_address):
            for p in players:
                rows[p] += out[p]
            bar.update(len(task[1]))
    return {p: sorted(r, key=lambda x: x["index"]) for p, r in rows.items()}


def evaluate_player(player: str, houses: list[str], env_cfg: EnvConfig, protocol: Protocol = Protocol(),
                    **kw) -> list[dict]:
    """:func:`evaluate_players` for one player."""
    return evaluate_players([player], houses, env_cfg, protocol, **kw)[player]


def episode_means(rows: list[dict]) -> dict:
    """Mean scores over episodes: solved ratio, steps and distance (all and solved), AUC,
    final coverage, Chamfer (units and metres)."""
    if not rows:
        return {}
    solved = [r for r in rows if r["solved"]]
    def mean(key: str, rs: list[dict] = rows) -> float | None:   # None (JSON null) where nothing to average
        return float(np.mean([float(r[key]) for r in rs])) if rs else None

    return {"episodes": len(rows), "solved_ratio": len(solved) / len(rows), "mean_steps": mean("steps"),
            "mean_steps_solved": mean("steps", solved), "mean_distance": mean("distance"),
            "auc_30": mean("auc_30"), "final_coverage_30": mean("final_coverage_30"),
            "chamfer": mean("chamfer"), "chamfer_m": mean("chamfer_m")}
