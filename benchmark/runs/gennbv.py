"""The GenNBV protocol: batch 12 set A, 30 steps without early stop; our baselines and a Scan-RL
policy beside GenNBV's published numbers.
"""
from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from benchmark.protocol import Budget, Protocol
from benchmark.runs.batches import current_doc, versions
from benchmark.runs.report import gennbv_markdown
from benchmark.scoring.against_ceilings import interval_text
from benchmark.scoring.evaluate import episode_means, evaluate_players, policy_digest
from benchmark.splits import check_dataset, load_split
from groundwork.atomic import write_text
from scanrl.agents.off_policy import OffPolicyConfig
from scanrl.agents.policy_card import read_card
from scanrl.agents.runconfig import TrainConfig
from scanrl.agents.train import train


def run_gennbv(out: str | Path = "results/benchmark", policy: str | None = None, data_dir: str | None = None,
               workers: int = 0, progress: bool = True, houses: int = 0, executor: str = "local",
               ray_address: str | None = None, budget: Budget | None = None) -> Path:
    """The GenNBV protocol's table for our baselines and Scan-RL: ``policy`` if given, else one
    trained with ``budget`` on the protocol's train houses (none if both are None)."""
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

        env = protocol.env_config("random", 1)
        cfg = TrainConfig(name=budget.run_name("gennbv"), houses=sp.train, episodes=budget.episodes,
                          off_policy=OffPolicyConfig(batch_size=budget.batch_size), algo=budget.algo,
                          data_dir=data_dir or "",
                          env=replace(env, max_steps=budget.train_max_steps))
        policy = str(train(cfg, out=out / "runs", progress=progress).policy)
    if policy:
        players.append((policy, "scan-rl"))
    results = {}
    key = {player: out / "gennbv" / f"{Path(player).stem}.json" for player, _ in players}
    # a policy file's cached result stands only for that very file
    todo = [p for p, _ in players if current_doc(key[p], "gennbv", p if Path(p).is_file() else None) is None]
    if todo:   # all players in one pass: each house is built once for all of them
        got = evaluate_players(todo, test, env_cfg, protocol, data_dir=data_dir, workers=workers, progress=progress,
                               desc="gennbv", executor=executor, ray_address=ray_address)
        for player, label in players:
            if player in got:
                doc = {"player": label, **versions("gennbv"), "summary": episode_means(got[player]),
                       "episodes": got[player]}
                if Path(player).is_file():
                    doc["policy_sha256"] = policy_digest(player)
                write_text(key[player], json.dumps(doc, indent=1) + "\n")
    for player, label in players:
        results[label] = json.loads(key[player].read_text())
    md = out / "gennbv.md"
    text = gennbv_markdown(results, len(test), protocol)
    if policy:
        card = read_card(policy) or {}
        text += _seen_in_training(policy, card, results["scan-rl"], results["information gain"])
        text += _over_seeds(card)
    write_text(md, text)
    return md


def _seen_in_training(policy: str, meta: dict, doc: dict, infogain: dict) -> str:
    """For a policy whose card ``meta`` (``NAME.json`` beside ``NAME.onnx``; empty if none) names
    the split it was trained on: how many of the protocol's houses it trained on, and its scores
    and information gain's on the others alone."""
    if "train_houses" not in meta:
        return ""
    split, seen = meta["trained_on"]["split"], set(meta["train_houses"])
    unseen = [r for r in doc["episodes"] if r["house"] not in seen]
    n = len(doc["episodes"])
    lines = ["", f"The Scan-RL policy (`{Path(policy).name}`) was trained on the {split} split's train houses: "
             f"{n - len(unseen)} of these {n} houses are among them."]
    if unseen:
        houses = {r["house"] for r in unseen}
        ours = episode_means(unseen)
        theirs = episode_means([r for r in infogain["episodes"] if r["house"] in houses])
        lines.append(f"On the other {len(unseen)} alone ({', '.join(sorted(houses))}): Scan-RL AUC "
                     f"{100 * ours['auc_30']:.1f}%, coverage@30 {100 * ours['final_coverage_30']:.1f}%, Chamfer "
                     f"{ours['chamfer']:.2f} units; information gain {100 * theirs['auc_30']:.1f}%, "
                     f"{100 * theirs['final_coverage_30']:.1f}%, {theirs['chamfer']:.2f}.")
    return "\n".join(lines) + "\n"


def _over_seeds(meta: dict) -> str:
    """For a policy shipped by ``benchmark seeds --ship`` (its card ``meta`` lists the seeds):
    each seed's normalized AUC@30 here and the interval over seeds and geometries together, so
    the row above, one seed, is read beside the spread of its training method."""
    over = meta.get("over_seeds", {}).get("gennbv")
    if not over or not meta.get("seeds"):
        return ""
    seeds = meta["seeds"]
    each = ", ".join(f"seed {r['seed']} {r['gennbv_normalized_auc_30']['value']:.1f}" for r in seeds)
    m = over["normalized_auc_30"]
    shipped = meta.get("config", {}).get("seed")
    which = f"seed {shipped}, " if shipped is not None else ""
    budget = meta.get("budget_env_steps", 0)
    return (f"\nScan-RL over its {len(seeds)} training seeds at {budget:,} env steps each (the "
            f"row above is the shipped one, {which}the median by view efficiency on the geometry track): normalized "
            f"AUC@30 {interval_text(m['mean'], digits=1)}, IQM {interval_text(m['iqm'], digits=1)} (95% interval over "
            f"seeds and geometries); {each}.\n")
