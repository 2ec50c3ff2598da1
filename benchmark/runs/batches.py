"""``benchmark run``, batch by batch: train one Scan-RL DQN on a batch's train houses (a house
drawn at random each episode), evaluate it greedily on the test houses and on train houses, and
run the 27-step circular baseline on the same houses; then Table 3 (:mod:`benchmark.runs.report`).

Each finished (split, batch) is one JSON file under ``OUT/SPLIT/``, written atomically, so a
rerun resumes with the next batch; the training run itself resumes from its checkpoint.
"""
from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

from benchmark.protocol import PROTOCOL_VERSION, Budget, Protocol
from benchmark.runs.report import solved_cell, table3
from benchmark.scoring.evaluate import episode_means, evaluate_players, policy_digest
from benchmark.splits import check_dataset, load_split, split_info
from groundwork.atomic import write_text
from groundwork.executor import run_tasks
from groundwork.seeding import rng_for
from groundwork.version import __version__
from scanrl.agents.off_policy import OffPolicyConfig
from scanrl.agents.runconfig import TrainConfig
from scanrl.agents.train import train
from scanrl.target_store import prepare


def versions(split: str) -> dict:
    info = split_info(split)
    return {"package_version": __version__, "protocol_version": PROTOCOL_VERSION,
            "split_version": info["split_version"], "dataset_version": info["dataset_version"]}


def eval_houses(houses: tuple[str, ...], n: int, key: str) -> list[str]:
    """All of ``houses`` (n = 0) or a fixed sample of ``n`` of them, in the split's order."""
    if n <= 0 or n >= len(houses):
        return list(houses)
    pick = rng_for("benchmark-eval-sample", key).choice(len(houses), n, replace=False)
    return [houses[i] for i in sorted(pick)]


def train_batch(split: str, batch: int, budget: Budget, runs: str, data_dir: str | None = None,
                progress: bool = True, torch_threads: int = 0, protocol: Protocol = Protocol()) -> dict:
    """Train (or resume, or reuse) the batch's Scan-RL DQN under the runs directory ``runs``;
    where its policy is and what it cost."""
    sp = load_split(split, batch)
    t0 = time.perf_counter()
    env_eval = protocol.env_config(split, batch)
    # built once into the target store (a progress bar, all cores): every reset after is a file read
    if budget.prepare:
        prepare(list(sp.train) + list(sp.test), env_eval, data_dir=data_dir, progress=progress)
    cfg = TrainConfig(name=budget.run_name(f"{split}_batch{batch:02d}"), houses=sp.train, episodes=budget.episodes,
                      off_policy=OffPolicyConfig(batch_size=budget.batch_size), algo=budget.algo,
                      data_dir=data_dir or "",
                      torch_threads=torch_threads, env=replace(env_eval, max_steps=budget.train_max_steps))
    run = train(cfg, out=runs, progress=progress)
    return {"policy": str(run.policy), "episodes": run.episodes, "timesteps": run.timesteps,
            "wall_s": round(time.perf_counter() - t0, 1)}


def current_doc(path: Path, split: str, policy: str | None = None) -> dict | None:
    """The batch document at ``path`` if it was scored under the current dataset, split and protocol
    versions (and, given ``policy``, with that very policy file); else None."""
    if not path.exists():
        return None
    doc = json.loads(path.read_text())
    if any(doc.get(k) != v for k, v in versions(split).items()):
        return None
    if policy is not None and doc.get("policy_sha256") != policy_digest(policy):
        return None
    return doc


def run_batch(split: str, batch: int, budget: Budget, out: Path, protocol: Protocol = Protocol(),
              data_dir: str | None = None, workers: int = 0, progress: bool = True, trained: dict | None = None,
              executor: str = "local", ray_address: str | None = None, runs: str | Path | None = None) -> dict:
    """Train (under ``runs``, default ``out/runs``) and score one batch of one split; returns (and
    writes, as ``out/SPLIT/batch_BB.json``) its result document."""
    path = out / split / f"batch_{batch:02d}.json"
    done = current_doc(path, split, trained["policy"] if trained else None)
    if done is not None:
        return done
    if path.exists():   # its numbers are another dataset's, split's, protocol's or policy's
        print(f"{path}: scored under other versions or with another policy file, scored again", flush=True)
    sp = load_split(split, batch)
    env_eval = protocol.env_config(split, batch)
    run = trained or train_batch(split, batch, budget, str(runs or out / "runs"), data_dir, progress,
                                 budget.torch_threads, protocol)
    t_eval = time.perf_counter()   # training's wall is run["wall_s"]: the total adds only what follows
    parts = {"train": eval_houses(sp.train, budget.train_eval_houses, f"{split}-{batch}-train"),
             "test": eval_houses(sp.test, budget.test_eval_houses, f"{split}-{batch}-test")}
    doc = {"split": split, "batch": batch, "budget": budget.name, "terminal_coverage": env_eval.terminal_coverage,
           **versions(split), "train_episodes": run["episodes"], "train_env_steps": run["timesteps"],
           "train_wall_s": run["wall_s"], "results": {}}
    for part, houses in parts.items():
        got = evaluate_players([run["policy"], "circ27"], houses, env_eval, protocol, data_dir=data_dir,
                               workers=workers, progress=progress, desc=f"{split} batch {batch} {part}",
                               executor=executor, ray_address=ray_address)
        for player, name in ((run["policy"], "scanrl"), ("circ27", "circ27")):
            doc["results"][f"{part}/{name}"] = {"summary": episode_means(got[player]), "episodes": got[player]}
    doc["policy_sha256"] = policy_digest(run["policy"])
    doc["wall_s"] = round(run["wall_s"] + time.perf_counter() - t_eval, 1)
    write_text(path, json.dumps(doc, indent=1) + "\n")
    return doc


def run(split: str, batches: list[int], budget: Budget, out: str | Path = "results/benchmark",
        data_dir: str | None = None, workers: int = 0, progress: bool = True, executor: str = "local",
        ray_address: str | None = None, runs: str | Path | None = None) -> Path:
    """Every batch of ``split``: its result file under ``out``, its training run under ``runs``
    (default ``out/runs``; apart, ``out`` holds only the small result files, which can be
    committed batch by batch while the runs stay local). Local: batch after batch, training on
    all cores, evaluating in a process pool. Ray: every batch's training is one task on the
    cluster, then every batch's evaluation runs as episode-chunk tasks."""
    check_dataset(data_dir, split)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = str(runs or out / "runs")
    todo = [b for b in batches if current_doc(out / split / f"batch_{b:02d}.json", split) is None]
    trained: dict[int, dict] = {}
    if executor == "ray" and todo:
        tasks = [(split, b, budget, runs, data_dir, False, budget.torch_threads or 1) for b in todo]
        for task, res in run_tasks(train_batch, tasks, workers, "ray", ray_address):
            trained[task[1]] = res
            print(f"{split} batch {task[1]}: trained ({res['wall_s'] / 60:.1f} min)", flush=True)
    for b in batches:
        doc = run_batch(split, b, budget, out, data_dir=data_dir, workers=workers, progress=progress,
                        trained=trained.get(b), executor=executor, ray_address=ray_address, runs=runs)
        print(f"{split} batch {b}: test Scan-RL {solved_cell(doc, 'test', 'scanrl')}, Circ "
              f"{solved_cell(doc, 'test', 'circ27')}; "
              f"train Scan-RL {solved_cell(doc, 'train', 'scanrl')}, Circ {solved_cell(doc, 'train', 'circ27')} "
              f"({doc['wall_s'] / 60:.1f} min)", flush=True)
    md, _, _ = table3(out, budget.name)
    return md
