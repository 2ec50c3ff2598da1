"""``benchmark generalist``: one Scan-RL policy for every batch.

The paper trains one policy per batch (``benchmark run --budget paper``). The generalist is one
policy trained on the train houses of all 12 batches of a split, for a wall-time budget, with
each house's own terminal coverage (:meth:`benchmark.protocol.Protocol.generalist_env_config`).
It is shipped as ONNX with a JSON card (``assets/policies/scanrl_SPLIT.onnx`` and ``.json``) and
scored batch by batch, greedily, on the batch's test houses and on a fixed sample of its train
houses, beside the 27-step circular path on the same houses: Table 3's trained column.

Every stage resumes: the targets are prepared once (the target store), the training run resumes
from its checkpoint until its wall time is spent, and each scored batch is one JSON file under
``RESULTS/SPLIT/``, written atomically, so a rerun goes on with the next batch.
"""
from __future__ import annotations

import json
import os
from dataclasses import asdict, replace
from pathlib import Path

from benchmark.protocol import PROTOCOL_VERSION, Budget, Protocol
from benchmark.published import TABLE3, TABLE3_COLUMNS, cell_ratio
from benchmark.runs.batches import eval_houses, run_batch, versions
from benchmark.runs.report import solved_cell
from benchmark.runs.setups import SETUP_DIR, apply_setup, setup_table
from benchmark.scoring.against_ceilings import interval_text, scored_stats
from benchmark.scoring.ceilings import CeilingError
from benchmark.scoring.evaluate import episode_means, evaluate_players, policy_digest
from benchmark.splits import check_dataset, load_split
from groundwork.atomic import atomic_path, write_csv, write_text
from groundwork.machine import cpu_model
from houses3k.model.ids import BATCHES, N_BATCHES
from scanrl.agents.runconfig import TrainConfig
from scanrl.agents.train import RunResult, read_episodes, train, trained_seconds
from scanrl.target_store import prepare

#: training wall time (minutes) of ``benchmark generalist``
DEFAULT_MINUTES = 90.0
#: train houses a batch scored (of 225); every test house (25) is scored
TRAIN_EVAL_HOUSES = 25
#: train houses a batch on which the kept policies are compared before one is shipped
PICK_HOUSES = 5


def train_houses(split: str) -> tuple[str, ...]:
    """The train houses of every batch, dealt batch by batch (the first house of each batch,
    then the second, ...), so any prefix of the list, such as the run's greedy check, spans
    every batch."""
    per_batch = [load_split(split, b).train for b in BATCHES]
    return tuple(h for row in zip(*per_batch, strict=True) for h in row)


def generalist_config(split: str, protocol: Protocol = Protocol(), data_dir: str | None = None, seed: int = 0,
                      **overrides) -> TrainConfig:
    """The generalist's training run: ``benchmark/configs/generalist.toml`` (100-step training
    episodes, a greedy check on one house a batch at each checkpoint, the best kept, and episodes
    unbounded: the run stops at its budget) over ``scanrl train``'s defaults (the benchmark
    study's winner), on the split's train houses of every batch in the split's env;
    ``overrides`` replace fields last."""
    base = TrainConfig(name=f"generalist_{split}", houses=train_houses(split), seed=seed, data_dir=data_dir or "",
                       env=protocol.generalist_env_config(split))
    cfg = apply_setup(base, setup_table("generalist"), str(SETUP_DIR / "generalist.toml"))
    return replace(cfg, **overrides) if overrides else cfg


def _kept(run: RunResult) -> list[Path]:
    """The policies the run kept: ``best.zip`` (if a checkpoint kept one) and ``policy.zip``."""
    return [p for p in (run.run_dir / "best.zip", run.policy) if p.exists()]


def pick(cfg: TrainConfig, run: RunResult, split: str, protocol: Protocol, data_dir: str | None, workers: int,
         progress: bool) -> tuple[Path, str]:
    """The policy to ship: of ``best.zip`` (the best greedy return on the run's check houses, one a
    batch, at a checkpoint) and ``policy.zip`` (the last), the one that solves more of a fixed draw
    of ``PICK_HOUSES`` train houses a batch (then the higher AUC@30): chosen on train houses only,
    so the test houses stay unseen. Returns it and a line saying why."""
    cands = _kept(run)
    if len(cands) == 1 or policy_digest(cands[0]) == policy_digest(cands[-1]):
        return cands[-1], f"{cands[-1].name}: the only policy the run kept"
    houses = [h for b in BATCHES
              for h in eval_houses(load_split(split, b).train, PICK_HOUSES, f"{split}-{b}-pick")]
    trained = set(cfg.houses)
    houses = [h for h in houses if h in trained] or list(cfg.houses[:N_BATCHES])
    env = replace(protocol.generalist_env_config(split), max_steps=protocol.eval_steps)
    got = evaluate_players([str(p) for p in cands], houses, env, protocol, data_dir=data_dir, workers=workers,
                           progress=progress, desc="pick")
    score_of = {p: episode_means(got[str(p)]) for p in cands}
    chosen = max(cands, key=lambda p: (score_of[p]["solved_ratio"], score_of[p]["auc_30"]))
    said = ", ".join(f"{p.name} solved {round(score_of[p]['solved_ratio'] * len(houses))}, AUC@30 "
                     f"{100 * score_of[p]['auc_30']:.1f}%" for p in cands)
    return chosen, (f"{chosen.name}: of best.zip (the best greedy return at a checkpoint) and policy.zip (the "
                    f"last), the one that solved more of {len(houses)} train houses ({PICK_HOUSES} a batch): {said}")


def _shipped_pick(run: RunResult, card_path: Path) -> tuple[Path, str] | None:
    """The run's policy that the card at ``card_path`` says was shipped, with the card's reason
    (a rerun does not pick again); None if the card is of another policy or missing."""
    if not card_path.exists():
        return None
    card = json.loads(card_path.read_text())
    for p in _kept(run):
        if policy_digest(p) == card.get("source_sha256"):
            return p, card["kept"]
    return None


def _card(cfg: TrainConfig, run: RunResult, split: str, onnx: Path, minutes: float) -> dict:
    done = read_episodes(run.run_dir / "episodes.csv")
    info = versions(split)
    conf = asdict(cfg)
    conf["houses"] = f"{len(cfg.houses)} train houses of the {split} split, batches 1-{N_BATCHES}"
    return {
        "name": onnx.stem, "file": onnx.name, "sha256": policy_digest(onnx),
        "algorithm": cfg.algo, "network": cfg.extractor, "action_space": cfg.env.action_space,
        "observation": f"(N, {cfg.env.frame_stack}, {cfg.env.image_size}, {cfg.env.image_size}) uint8",
        "trained_on": {"split": split, "part": "train", "batches": list(BATCHES), "houses": len(cfg.houses),
                       **({"shapes": cfg.shapes, "shapes_seed": cfg.shapes_seed, "shape_share": cfg.shape_share,
                           "shape_sets": cfg.shape_sets} if cfg.shapes else {})},
        "dataset_hash": info["dataset_version"]["dataset_hash"],
        "generator_version": info["dataset_version"]["generator_version"], "versions": info,
        "env_steps": int(done[-1]["timesteps"]) if done else run.timesteps, "episodes": len(done),
        "wall_s": trained_seconds(run.run_dir, done) or run.wall_s, "budget_minutes": minutes,
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count()},
        # the env as scanrl eval reads it back (a field left at None is its default, as in TOML)
        "env": {k: v for k, v in asdict(cfg.env).items() if v is not None}, "config": conf, "scores": {},
        "train_houses": list(cfg.houses),
    }


def ship(cfg: TrainConfig, run: RunResult, split: str, dest: Path, minutes: float, chosen: Path,
         why: str) -> tuple[Path, Path]:
    """Export ``chosen`` (a policy of the run) to ``dest/scanrl_SPLIT.onnx`` (checked against
    torch) and write its card beside it; if that very policy is shipped already, nothing is
    redone and the card's scores stay."""
    from scanrl.agents.onnx_export import export_onnx

    dest.mkdir(parents=True, exist_ok=True)
    onnx, card_path = dest / f"scanrl_{split}.onnx", dest / f"scanrl_{split}.json"
    source = policy_digest(chosen)
    if card_path.exists() and onnx.exists():
        old = json.loads(card_path.read_text())
        if old.get("source_sha256") == source and old.get("sha256") == policy_digest(onnx):
            return onnx, card_path
    with atomic_path(onnx) as tmp:
        export_onnx(chosen, tmp)
    card = {**_card(cfg, run, split, onnx, minutes), "source_sha256": source, "kept": why}
    write_text(card_path, json.dumps(card, indent=1) + "\n")
    return onnx, card_path


def score(onnx: Path, card_path: Path, split: str, results: Path, batches: list[int], protocol: Protocol,
          data_dir: str | None, workers: int, progress: bool, train_eval_houses: int = TRAIN_EVAL_HOUSES,
          test_eval_houses: int = 0) -> list[dict]:
    """Score the shipped policy batch by batch (one JSON each under ``results/SPLIT/``; a batch
    already scored with this very file is kept), then record the summaries on its card."""
    card = json.loads(card_path.read_text())
    budget = Budget("generalist", episodes=card["episodes"], train_eval_houses=train_eval_houses,
                    test_eval_houses=test_eval_houses)
    trained = {"policy": str(onnx), "episodes": card["episodes"], "timesteps": card["env_steps"],
               "wall_s": card["wall_s"]}
    docs = []
    for b in batches:
        doc = run_batch(split, b, budget, results, protocol=protocol, data_dir=data_dir, workers=workers,
                        progress=progress, trained=trained)
        docs.append(doc)
        card["scores"][f"batch_{b:02d}"] = {k: v["summary"] for k, v in doc["results"].items()}
        card["scores_dataset_hash"] = doc["dataset_version"]["dataset_hash"]
        write_text(card_path, json.dumps(card, indent=1) + "\n")
        print(f"{split} batch {b}: test {_cell(doc, 'test', 'scanrl')} (Circ-27 {_cell(doc, 'test', 'circ27')}), "
              f"train {_cell(doc, 'train', 'scanrl')}", flush=True)
    return docs


def _cell(doc: dict, part: str, player: str) -> str:
    """:func:`~benchmark.runs.report.solved_cell` with the mean steps on solved houses."""
    steps = doc["results"][f"{part}/{player}"]["summary"]["mean_steps_solved"]
    return solved_cell(doc, part, player) + (f", {steps:.1f} steps" if steps is not None else "")


def table(results: Path, split: str, card: dict) -> Path:
    """Table 3's trained column for ``split`` as Markdown and CSV under ``results``: per batch,
    the generalist and Circ-27 on test and train houses (solved, mean steps on solved houses),
    the paper's per-batch Scan-RL in brackets; and a PNG of the solved ratios."""
    docs = {}
    for b in BATCHES:
        p = results / split / f"batch_{b:02d}.json"
        if p.exists():
            docs[b] = json.loads(p.read_text())
    lines = [
        f"# Table 3, trained column: the generalist Scan-RL, {split} split", "",
        f"One policy (`{card['file']}`, {card['algorithm'].upper()}, {card['network']} network) trained "
        f"{card['wall_s'] / 60:.0f} min ({card['env_steps']:,} env steps, {card['episodes']:,} episodes) on "
        f"{card['machine']['cpu']} ({card['machine']['cores']} cores) over the {card['trained_on']['houses']} train "
        f"houses of all 12 batches; dataset `{card['dataset_hash'][:16]}...`{_scored_on(card, docs)}. Greedy, 50 "
        "steps; solved = the batch's "
        "terminal coverage (87% for batches "
        + ", ".join(str(b) for b in Protocol().low_batches(split))
        + ", else 96%). Cells: solved / houses, mean steps on solved houses. The paper's Scan-RL (one policy per "
        "batch) in brackets. Train: a fixed sample of the batch's 225 train houses.", "",
        "| batch | test: generalist [paper] | test: Circ-27 | test AUC@30: generalist / Circ-27 | "
        "train: generalist [paper] | train: Circ-27 |",
        "|---|---|---|---|---|---|",
    ]
    rows, at_least_paper = [], 0
    for b, d in docs.items():
        paper_test = TABLE3[b][TABLE3_COLUMNS[split, "test", "scanrl"]]
        paper_train = TABLE3[b][TABLE3_COLUMNS[split, "train", "scanrl"]]
        ours, circ = d["results"]["test/scanrl"]["summary"], d["results"]["test/circ27"]["summary"]
        at_least_paper += ours["solved_ratio"] >= cell_ratio(paper_test)
        lines.append(f"| {b} | {_cell(d, 'test', 'scanrl')} [{paper_test}] | {_cell(d, 'test', 'circ27')} | "
                     f"{100 * ours['auc_30']:.1f} / {100 * circ['auc_30']:.1f} | "
                     f"{_cell(d, 'train', 'scanrl')} [{paper_train}] | {_cell(d, 'train', 'circ27')} |")
        row = {"batch": b}
        for part in ("test", "train"):
            for pl in ("scanrl", "circ27"):
                s = d["results"][f"{part}/{pl}"]["summary"]
                row[f"{part}_{pl}_solved"] = round(s["solved_ratio"] * s["episodes"])
                row[f"{part}_{pl}_episodes"] = s["episodes"]
                row[f"{part}_{pl}_steps_solved"] = s["mean_steps_solved"]
                row[f"{part}_{pl}_auc_30"] = s["auc_30"]
            row[f"paper_{part}_scanrl"] = TABLE3[b][TABLE3_COLUMNS[split, part, "scanrl"]]
        rows.append(row)
    if docs:
        solved = [r for d in docs.values() for r in d["results"]["test/scanrl"]["episodes"] if r["solved"]]
        mean = f"{sum(r['steps'] for r in solved) / len(solved):.1f}" if solved else "-"
        lines += ["", f"Test houses solved at least as often as by the paper's per-batch policy: {at_least_paper} of "
                      f"{len(docs)} batches; mean steps on every solved test house: {mean}."]
        lines += _ceiling_lines(docs, split, rows)
    md = results / f"table3_generalist_{split}.md"
    write_text(md, "\n".join(lines) + "\n")
    write_csv(results / f"table3_generalist_{split}.csv", rows)
    if docs:
        _plot(docs, split, results / f"table3_generalist_{split}.png")
    return md


def _ceiling_lines(docs: dict[int, dict], split: str, rows: list[dict]) -> list[str]:
    """The current protocol on the same test episodes: per batch, the generalist's and Circ-27's view
    efficiency with 95% intervals over the batch's geometries (added to the CSV ``rows``), and
    over all the test houses, stratified by batch. Nothing where the split's track has no
    ceilings for the dataset the batches were scored on."""
    try:
        per_batch = {b: {pl: scored_stats(d["results"][f"test/{pl}"]["episodes"], split)[1]
                         for pl in ("scanrl", "circ27")} for b, d in docs.items()}
    except (CeilingError, KeyError):
        return []
    lines = ["", f"## Under protocol {PROTOCOL_VERSION}", "",
             "View efficiency (SPL-style: solved x fewest steps / max(fewest, steps), the fewest from the "
             f"track's ceilings, `benchmark/ceilings/{split}.json`: proven by the exact search), mean [95% "
             "stratified-bootstrap interval over geometries], on the same test episodes:", "",
             "| batch | generalist | Circ-27 |", "|---|---|---|"]
    for row in rows:
        b = row["batch"]
        for pl in ("scanrl", "circ27"):
            iv = per_batch[b][pl]["metrics"]["view_efficiency"]["mean"]
            row[f"test_{pl}_view_efficiency"] = iv["value"]
            row[f"test_{pl}_view_efficiency_lo"], row[f"test_{pl}_view_efficiency_hi"] = iv["lo"], iv["hi"]
        lines.append(f"| {b} | {interval_text(per_batch[b]['scanrl']['metrics']['view_efficiency']['mean'])} | "
                     f"{interval_text(per_batch[b]['circ27']['metrics']['view_efficiency']['mean'])} |")
    lines.append("")
    for pl, label in (("scanrl", "generalist"), ("circ27", "Circ-27")):
        st = scored_stats([r for d in docs.values() for r in d["results"][f"test/{pl}"]["episodes"]], split)[1]
        m = st["metrics"]
        lines.append(f"- {label}, all {sum(len(u) for u in st['units'].values())} test geometries (strata: batches): "
                     f"view efficiency {interval_text(m['view_efficiency']['mean'])}, IQM "
                     f"{interval_text(m['view_efficiency']['iqm'])}; normalized AUC@30 "
                     f"{interval_text(m['normalized_auc_30']['mean'], digits=1)}.")
    return lines


def _scored_on(card: dict, docs: dict[int, dict]) -> str:
    """", scored on dataset `...`" where the batches were scored on another dataset than the one
    the policy trained on (``benchmark generalist --rescore`` after a new dataset version)."""
    scored = sorted({d["dataset_version"]["dataset_hash"] for d in docs.values()} - {card["dataset_hash"]})
    return "".join(f", scored on dataset `{h[:16]}...`" for h in scored)


def _plot(docs: dict[int, dict], split: str, path: Path) -> None:
    # matplotlib: loaded only to draw a figure
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from scanrl.plots import save_figure

    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    bs = sorted(docs)
    x = np.arange(len(bs))
    players = (("scanrl", "generalist Scan-RL", "C0"), ("circ27", "Circ-27", "C1"))
    for col, part in enumerate(("test", "train")):
        top, bottom = axes[0, col], axes[1, col]
        for k, (pl, label, color) in enumerate(players):
            summ = [docs[b]["results"][f"{part}/{pl}"]["summary"] for b in bs]
            top.bar(x + (k - 1) * 0.27, [s["solved_ratio"] for s in summ], 0.27, label=label, color=color)
            steps = [s["mean_steps_solved"] if s["mean_steps_solved"] is not None else np.nan for s in summ]
            bottom.bar(x + (k - 0.5) * 0.4, steps, 0.4, label=label, color=color)
        paper = [cell_ratio(TABLE3[b][TABLE3_COLUMNS[split, part, "scanrl"]]) for b in bs]
        top.bar(x + 0.27, paper, 0.27, label="paper's Scan-RL (one policy a batch)", color="C7")
        n = docs[bs[0]]["results"][f"{part}/scanrl"]["summary"]["episodes"]
        top.set_title(f"{split} split, {part} houses ({n} a batch)")
        top.set_ylim(0, 1.05)
        bottom.set_xticks(x, [str(b) for b in bs])
        bottom.set_xlabel("batch")
        for ax in (top, bottom):
            ax.grid(axis="y", alpha=0.3)
    axes[0, 0].set_ylabel("solved ratio (50 steps)")
    axes[1, 0].set_ylabel("mean steps, solved houses")
    axes[0, 1].legend(fontsize=8, loc="lower right", framealpha=0.95)
    fig.suptitle("One generalist policy against Circ-27 and the paper's per-batch policies")
    fig.tight_layout()
    save_figure(fig, path, dpi=100)


def generalist(split: str = "geometry", minutes: float = DEFAULT_MINUTES, out: str | Path = "results/generalist",
               dest: str | Path = "assets/policies", results: str | Path = "docs/results/generalist",
               batches: list[int] | None = None, data_dir: str | None = None, workers: int = 0, progress: bool = True,
               train_eval_houses: int = TRAIN_EVAL_HOUSES, test_eval_houses: int = 0, **overrides) -> Path:
    """Prepare the houses, train the generalist for ``minutes`` (resuming), ship it to ``dest``
    and score it on ``batches`` into ``results``; returns the table's path. ``overrides`` replace
    :class:`~scanrl.agents.runconfig.TrainConfig` fields of :func:`generalist_config`;
    ``test_eval_houses`` > 0 scores a fixed sample of each batch's test houses (0: all 25)."""
    if minutes <= 0:
        raise ValueError(f"minutes must be > 0, got {minutes}")
    check_dataset(data_dir, split)
    protocol = Protocol()
    cfg = generalist_config(split, protocol, data_dir, **overrides)
    batches = batches or list(BATCHES)
    tests = [h for b in batches for h in eval_houses(load_split(split, b).test, test_eval_houses, f"{split}-{b}-test")]
    prepare(list(dict.fromkeys(cfg.target_ids() + tests)), cfg.env, data_dir=data_dir, progress=progress)
    run = train(cfg, out=out, progress=progress, max_wall_s=60 * minutes)
    chosen, why = _shipped_pick(run, Path(dest) / f"scanrl_{split}.json") or pick(
        cfg, run, split, protocol, data_dir, workers, progress)
    onnx, card_path = ship(cfg, run, split, Path(dest), minutes, chosen, why)
    print(f"{onnx}: shipped ({card_path.name} beside it)", flush=True)
    score(onnx, card_path, split, Path(results), batches, protocol, data_dir, workers, progress, train_eval_houses,
          test_eval_houses)
    return table(Path(results), split, json.loads(card_path.read_text()))


def shipped_table(split: str = "geometry", dest: str | Path = "assets/policies",
                  results: str | Path = "docs/results/generalist") -> Path:
    """:func:`table` of the batches scored under ``results`` for the policy shipped in ``dest``,
    scoring nothing: the ceiling columns are computed from the batches' episodes against the
    current protocol's ceilings."""
    card_path = Path(dest) / f"scanrl_{split}.json"
    if not card_path.exists():
        raise FileNotFoundError(f"{card_path}: no shipped {split} policy (train one with `benchmark generalist`)")
    return table(Path(results), split, json.loads(card_path.read_text()))


def rescore(split: str = "geometry", dest: str | Path = "assets/policies",
            results: str | Path = "docs/results/generalist", batches: list[int] | None = None,
            data_dir: str | None = None, workers: int = 0, progress: bool = True,
            train_eval_houses: int = TRAIN_EVAL_HOUSES, test_eval_houses: int = 0) -> Path:
    """Score the policy shipped in ``dest`` (``scanrl_SPLIT.onnx`` and its card) on the current
    dataset without training it again: after a new dataset version, a batch scored on the
    earlier one is scored again, and the card, which keeps the dataset the policy trained on,
    records the one its scores are from (``scores_dataset_hash``). Returns the table's path."""
    onnx, card_path = Path(dest) / f"scanrl_{split}.onnx", Path(dest) / f"scanrl_{split}.json"
    for p in (onnx, card_path):
        if not p.exists():
            raise FileNotFoundError(f"{p}: no shipped {split} policy (train one with `benchmark generalist`)")
    check_dataset(data_dir, split)
    protocol = Protocol()
    batches = batches or list(BATCHES)
    env = protocol.generalist_env_config(split)
    houses = [h for b in batches for sp in [load_split(split, b)]
              for h in eval_houses(sp.test, test_eval_houses, f"{split}-{b}-test")
              + eval_houses(sp.train, train_eval_houses, f"{split}-{b}-train")]
    prepare(houses, env, data_dir=data_dir, progress=progress)
    score(onnx, card_path, split, Path(results), batches, protocol, data_dir, workers, progress, train_eval_houses,
          test_eval_houses)
    return table(Path(results), split, json.loads(card_path.read_text()))

