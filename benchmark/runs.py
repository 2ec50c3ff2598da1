"""``benchmark run``: per batch, train one Scan-RL DQN on the split's train houses (a house drawn
at random each episode), evaluate it greedily on the test houses and on train houses, and run the
27-step circular baseline on the same houses; then Table 3 as Markdown + CSV and a plot of the
solved ratios.

Each finished (split, batch) is one JSON file under ``OUT/SPLIT/``, written atomically, so a
rerun resumes with the next batch; the training run itself resumes from its checkpoint.
"""
from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from benchmark.evaluate import evaluate_players, policy_digest, summarise
from benchmark.protocol import PROTOCOL_VERSION, Budget, Protocol
from benchmark.splits import check_dataset, load_split, split_info
from houses3k.core.atomic import write_csv, write_text
from houses3k.core.seeding import rng_for
from houses3k.core.version import __version__
from scanrl.plots import save_figure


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


def train_batch(split: str, batch: int, budget: Budget, out: str, data_dir: str | None = None,
                progress: bool = True, torch_threads: int = 0, protocol: Protocol = Protocol()) -> dict:
    """Train (or resume, or reuse) the batch's Scan-RL DQN; where its policy is and what it cost."""
    from scanrl.agents.runconfig import TrainConfig
    from scanrl.agents.train import train

    sp = load_split(split, batch)
    t0 = time.perf_counter()
    env_eval = protocol.env_config(split, batch)
    cfg = TrainConfig(name=f"{split}_batch{batch:02d}_{budget.name}", houses=sp.train, episodes=budget.episodes,
                      batch_size=budget.batch_size, data_dir=data_dir or "", torch_threads=torch_threads,
                      env=replace(env_eval, max_steps=budget.train_max_steps))
    run = train(cfg, out=Path(out) / "runs", progress=progress)
    return {"policy": str(run.policy), "episodes": run.episodes, "timesteps": run.timesteps,
            "wall_s": round(time.perf_counter() - t0, 1)}


def run_batch(split: str, batch: int, budget: Budget, out: Path, protocol: Protocol = Protocol(),
              data_dir: str | None = None, workers: int = 0, progress: bool = True, trained: dict | None = None,
              executor: str = "local", ray_address: str | None = None) -> dict:
    """Train and score one batch of one split; returns (and writes) its result document."""
    path = out / split / f"batch_{batch:02d}.json"
    if path.exists():
        return json.loads(path.read_text())
    sp = load_split(split, batch)
    t0 = time.perf_counter()
    env_eval = protocol.env_config(split, batch)
    run = trained or train_batch(split, batch, budget, str(out), data_dir, progress, budget.torch_threads, protocol)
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
            doc["results"][f"{part}/{name}"] = {"summary": summarise(got[player]), "episodes": got[player]}
    doc["policy_sha256"] = policy_digest(run["policy"])
    doc["wall_s"] = round(run["wall_s"] + time.perf_counter() - t0, 1)
    write_text(path, json.dumps(doc, indent=1) + "\n")
    return doc


def _cell(doc: dict | None, part: str, player: str) -> str:
    if doc is None:
        return "-"
    s = doc["results"][f"{part}/{player}"]["summary"]
    return f"{round(s['solved_ratio'] * s['episodes'])}/{s['episodes']}"


def table3(out: Path, budget: str) -> tuple[Path, Path, Path]:
    """Table 3 from the batch files under ``out``: Markdown with the paper's numbers in
    brackets, a CSV, and a PNG of solved ratios per batch."""
    from benchmark.published import TABLE3, TABLE3_COLUMNS

    docs = {}
    for split in ("random", "geometry"):
        for b in range(1, 13):
            p = out / split / f"batch_{b:02d}.json"
            if p.exists():
                d = json.loads(p.read_text())
                if d["budget"] == budget:
                    docs[split, b] = d
    cols = [(s, part, pl) for s in ("random", "geometry") for part in ("train", "test") for pl in ("scanrl", "circ27")]
    lines = [f"# Table 3: solved houses per batch (budget `{budget}`)", "",
             "Solved = terminal coverage within 50 steps (96%; 87% for batches 8 and 10 on the random split and "
             "7, 8 and 10 on the geometry split). Scan-RL greedy; Circ = the 27-step circular path. Our count "
             "first, the paper's in brackets. Train columns evaluate the budget's sample of train houses.", "",
             "| batch | " + " | ".join(f"{s} {part} {'Scan-RL' if pl == 'scanrl' else 'Circ'}" for s, part, pl in cols)
             + " | train min |", "|" + "---|" * (len(cols) + 2)]
    rows = []
    for b in range(1, 13):
        cells, row = [], {"batch": b}
        for s, part, pl in cols:
            c = _cell(docs.get((s, b)), part, pl)
            cells.append(f"{c} [{TABLE3[b][TABLE3_COLUMNS[s, part, pl]]}]")
            row[f"{s}_{part}_{pl}"] = c
            row[f"paper_{s}_{part}_{pl}"] = TABLE3[b][TABLE3_COLUMNS[s, part, pl]]
        mins = " / ".join(f"{docs[s, b]['train_wall_s'] / 60:.1f}" if (s, b) in docs else "-" for s in ("random", "geometry"))
        rows.append(row)
        lines.append(f"| {b} | " + " | ".join(cells) + f" | {mins} |")
    md = out / f"table3_{budget}.md"
    write_text(md, "\n".join(lines) + "\n")
    cp = out / f"table3_{budget}.csv"
    write_csv(cp, rows)
    png = _plot(docs, out / f"table3_{budget}.png", budget)
    return md, cp, png


def _plot(docs: dict, path: Path, budget: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.2), sharey=True)
    x = np.arange(1, 13)
    for ax, split in zip(axes, ("random", "geometry")):
        for k, (part, pl, style) in enumerate((("train", "scanrl", "C0"), ("train", "circ27", "C1"),
                                               ("test", "scanrl", "C2"), ("test", "circ27", "C3"))):
            vals = [docs[split, b]["results"][f"{part}/{pl}"]["summary"]["solved_ratio"] if (split, b) in docs else np.nan
                    for b in x]
            ax.bar(x + (k - 1.5) * 0.2, vals, 0.2, color=style,
                   label=f"{'Scan-RL' if pl == 'scanrl' else 'Circ (27 steps)'}, {part}")
        ax.set_title(f"{split} split")
        ax.set_xlabel("batch")
        ax.set_xticks(x)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("solved ratio")
    axes[0].set_ylim(0, 1.05)
    axes[1].legend(fontsize=8, loc="lower right")
    fig.suptitle(f"Houses solved within 50 steps (budget {budget})")
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
    return path


def run(split: str, batches: list[int], budget: Budget, out: str | Path = "results/benchmark",
        data_dir: str | None = None, workers: int = 0, progress: bool = True, executor: str = "local",
        ray_address: str | None = None) -> Path:
    """Every batch of ``split``. Local: batch after batch, training on all cores, evaluating
    in a process pool. Ray: every batch's training is one task on the cluster, then every
    batch's evaluation runs as episode-chunk tasks."""
    from houses3k.core.executor import run_tasks

    check_dataset(data_dir, split)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    todo = [b for b in batches if not (out / split / f"batch_{b:02d}.json").exists()]
    trained: dict[int, dict] = {}
    if executor == "ray" and todo:
        tasks = [(split, b, budget, str(out), data_dir, False, budget.torch_threads or 1) for b in todo]
        for task, res in run_tasks(train_batch, tasks, workers, "ray", ray_address):
            trained[task[1]] = res
            print(f"{split} batch {task[1]}: trained ({res['wall_s'] / 60:.1f} min)", flush=True)
    for b in batches:
        doc = run_batch(split, b, budget, out, data_dir=data_dir, workers=workers, progress=progress,
                        trained=trained.get(b), executor=executor, ray_address=ray_address)
        print(f"{split} batch {b}: test Scan-RL {_cell(doc, 'test', 'scanrl')}, Circ {_cell(doc, 'test', 'circ27')}; "
              f"train Scan-RL {_cell(doc, 'train', 'scanrl')}, Circ {_cell(doc, 'train', 'circ27')} "
              f"({doc['wall_s'] / 60:.1f} min)", flush=True)
    md, _, _ = table3(out, budget.name)
    return md


def run_gennbv(out: str | Path = "results/benchmark", policy: str | None = None, data_dir: str | None = None,
               workers: int = 0, progress: bool = True, houses: int = 0, executor: str = "local",
               ray_address: str | None = None, budget: Budget | None = None) -> Path:
    """The GenNBV protocol's table for our baselines and Scan-RL: ``policy`` if given, else one
    trained with ``budget`` on the protocol's train houses (none if both are None)."""
    from benchmark.published import GENNBV

    check_dataset(data_dir, "gennbv")
    out = Path(out)
    protocol = Protocol()
    sp = load_split("gennbv", 0)
    test = list(sp.test[:houses] if houses else sp.test)
    env_cfg = protocol.env_config("gennbv", 12)
    players = [("random", "random"), ("circ27", "uniform hemisphere (circular, 27 views)"),
               ("infogain", "information gain"), ("oracle", "greedy oracle")]
    if policy is None and budget is not None:
        # Scan-RL trained on the protocol's own train houses (batches 1-5 and 11, set A), with
        # the multi-house env and terminal coverage
        from scanrl.agents.runconfig import TrainConfig
        from scanrl.agents.train import train

        env = protocol.env_config("random", 1)
        cfg = TrainConfig(name=f"gennbv_{budget.name}", houses=sp.train, episodes=budget.episodes,
                          batch_size=budget.batch_size, data_dir=data_dir or "",
                          env=replace(env, max_steps=budget.train_max_steps))
        policy = str(train(cfg, out=out / "runs", progress=progress).policy)
    if policy:
        players.append((policy, "scan-rl"))
    results = {}
    key = {player: out / "gennbv" / f"{Path(player).stem}.json" for player, _ in players}
    todo = [p for p, _ in players if not key[p].exists()]
    if todo:   # all players in one pass: each house is built once for all of them
        got = evaluate_players(todo, test, env_cfg, protocol, data_dir=data_dir, workers=workers, progress=progress,
                               desc="gennbv", executor=executor, ray_address=ray_address)
        for player, label in players:
            if player in got:
                doc = {"player": label, **versions("gennbv"), "summary": summarise(got[player]),
                       "episodes": got[player]}
                write_text(key[player], json.dumps(doc, indent=1) + "\n")
    for player, label in players:
        results[label] = json.loads(key[player].read_text())
    lines = ["# GenNBV protocol on our Houses3K", "",
             f"Batch 12, set A, houses 1-{len(test)}; {protocol.gennbv_steps} steps, no early stop. AUC = mean coverage "
             "after steps 1-30; accuracy = symmetric Chamfer distance between the TSDF surface voxels and the GT "
             "points, in scene units (the paper's cm) and in metres. GenNBV's published numbers in brackets.", "",
             "| method | AUC (%) | final coverage (%) | Chamfer (units) | Chamfer (m) |", "|---|---|---|---|---|"]
    for label, doc in results.items():
        s = doc["summary"]
        pub = GENNBV.get(label.split(" (")[0])
        ref = (lambda i: f" [{pub[i]}]") if pub else (lambda i: "")
        lines.append(f"| {label} | {100 * s['auc_30']:.1f}{ref(0)} | {100 * s['final_coverage_30']:.1f}{ref(1)} | "
                     f"{s['chamfer']:.2f}{ref(2)} | {s['chamfer_m']:.3f} |")
    for name, pub in GENNBV.items():
        if name not in results and name not in ("uniform hemisphere",):
            lines.append(f"| {name} (published only) | [{pub[0]}] | [{pub[1]}] | [{pub[2]}] | - |")
    md = out / "gennbv.md"
    write_text(md, "\n".join(lines) + "\n")
    return md
