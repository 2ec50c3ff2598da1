"""``benchmark seeds``: the generalist trained with several seeds at one budget in env steps,
each seed scored against the tracks' ceilings, and the median seed shipped.

One seed's result says little about a training method: the spread over seeds is part of the
result. Each seed is the run of :func:`benchmark.runs.generalist.generalist_config` with its own
seed, stopped at the same number of env steps (not wall time: a step budget is what makes seeds,
machines and submissions comparable). A finished seed is one JSON under ``RESULTS/SPLIT/seeds/``,
written atomically, so a rerun, on this machine or a fresh one, goes on with the next seed; the
JSON keeps every scored episode, the learning curve, the card the policy would ship with, the
digests of its ONNX file and of its weights, and the command that rebuilds it. The ONNX itself
goes under ``WEIGHTS/SPLIT/`` (``results/seeds/weights`` by default, outside the repository):
results are committed, weights only when shipped.

- :func:`run_seed` trains one seed (resuming), picks its policy as the generalist does, exports it
  and scores it on the split's track and on the gennbv track. A seed scored under an earlier
  protocol is rescored from the episodes it keeps (:func:`rescore_seed`), not trained again.
- :func:`seeds_table` tabulates the seeds that are done: each seed's view efficiency and
  normalized AUC@30 with its interval over geometries, and the interval over seeds and
  geometries together (a geometry's unit: its mean over houses and seeds); a variant's table
  (``--set``) compares its seeds with the generalist's (``against``).
- :func:`ship_median` ships the median seed by the split track's view efficiency (not the best:
  the shipped file should be what the method typically gives), its card listing every seed.
"""
from __future__ import annotations

import hashlib
import json
import shutil
import statistics
from pathlib import Path
from typing import Any

import numpy as np

from benchmark.protocol import PROTOCOL_VERSION, Protocol
from benchmark.runs.batches import versions
from benchmark.runs.generalist import _card, generalist_config, pick
from benchmark.scoring.against_ceilings import METRICS_V2, interval_text, ranking_metric, score_track, scored_stats
from benchmark.scoring.evaluate import policy_digest
from benchmark.scoring.intervals import geometry_scores, iqm, mean, probability_of_improvement, stratified_interval
from benchmark.splits import check_dataset
from benchmark.tracks import track_episodes
from groundwork.atomic import atomic_path, write_text
from houses3k.model.ids import BATCHES, parse_house_id, parse_int_range
from scanrl.agents.policy_file import weights_digest
from scanrl.agents.runconfig import with_settings
from scanrl.agents.train import read_episodes, train, trained_seconds
from scanrl.target_store import prepare

#: env steps a seed trains: about what the generalist shipped with protocol 1 took in its 30 minutes
SEED_ENV_STEPS = 150_000
#: the seeds of ``benchmark seeds``
DEFAULT_SEEDS = (0, 1, 2, 3, 4)
#: the learning curve's bins, in env steps
CURVE_BIN_STEPS = 10_000
#: tracks every seed is scored on, beside its split's own
EXTRA_TRACKS = ("gennbv",)
#: what seeds must share to be one result, or to be compared (a variant's seeds differ in settings too)
COMPARABLE_FIELDS = ("budget_env_steps", "dataset_hash", "protocol_version", "max_houses")
#: what a variant's settings may not change: the houses it trains on, its seed, its budget
FIXED_SETTINGS = ("name", "house", "houses", "seed", "episodes", "data_dir", "target_mesh")


class SeedsError(ValueError):
    """Seed results that cannot be combined (another budget, dataset or protocol)."""


def seed_dir(results: str | Path, split: str) -> Path:
    return Path(results) / split / "seeds"


def seed_json(results: str | Path, split: str, seed: int) -> Path:
    return seed_dir(results, split) / f"seed_{seed}.json"


#: where ``benchmark seeds`` writes the seeds' ONNX files: outside the repository, as training runs are
DEFAULT_WEIGHTS = "results/seeds/weights"


def seed_onnx(weights: str | Path, split: str, seed: int, settings: dict[str, Any]) -> Path:
    """Where seed ``seed`` of a variant of ``settings`` keeps its ONNX under ``weights``."""
    return Path(weights) / split / f"seed_{seed}{settings_tag(settings)}.onnx"


def rebuild_command(split: str, seed: int, env_steps: int, settings: dict[str, Any], results: str | Path) -> str:
    """The command line that trains, exports and scores the seed again."""
    sets = "".join(f" --set {k}={json.dumps(v) if not isinstance(v, str) else v}" for k, v in settings.items()
                   if not isinstance(v, dict))
    sets += "".join(f" --set {k}.{kk}={json.dumps(vv)}" for k, v in settings.items() if isinstance(v, dict)
                    for kk, vv in v.items())
    return f"benchmark seeds --split {split} --seeds {seed} --env-steps {env_steps}{sets} --results {results}"


def find_seed_onnx(doc: dict[str, Any], results: str | Path, weights: str | Path = DEFAULT_WEIGHTS) -> Path:
    """The ONNX a seed's JSON was scored with: under ``weights``, or beside the JSON (where seeds
    were committed before weights moved out of the results); checked by its digest. A SeedsError
    says how to get it back where it is in neither."""
    split, seed = doc["split"], doc["seed"]
    places = [seed_onnx(weights, split, seed, doc.get("settings", {})), seed_dir(results, split) / doc["onnx"]]
    for p in places:
        if p.exists():
            if policy_digest(p) != doc["onnx_sha256"]:
                raise SeedsError(f"{p}: not the file seed {seed} was scored with (sha256 differs)")
            return p
    how = doc.get("rebuild") or rebuild_command(split, seed, doc["budget_env_steps"], doc.get("settings", {}), results)
    raise SeedsError(f"{places[0]}: seed {seed}'s ONNX (sha256 {doc['onnx_sha256'][:16]}) is not here: rebuild it "
                     f"with `{how}`, or restore a committed copy (docs/results/generalist/WEIGHTS.md)")


def learning_curve(episodes: list[dict], bin_steps: int = CURVE_BIN_STEPS) -> list[dict[str, Any]]:
    """Training episodes binned by the env steps at their end: per bin its last step count, the
    episodes it holds, their mean coverage, solved share and mean steps."""
    bins: dict[int, list[dict]] = {}
    for e in episodes:
        bins.setdefault(int(e["timesteps"]) // bin_steps, []).append(e)
    return [{"env_steps": (k + 1) * bin_steps, "episodes": len(es),
             "coverage": round(float(np.mean([float(e["coverage"]) for e in es])), 4),
             "solved": round(float(np.mean([int(e["solved"]) for e in es])), 4),
             "steps": round(float(np.mean([int(e["steps"]) for e in es])), 2)} for k, es in sorted(bins.items())]


def _compact(rows: list[dict]) -> list[dict]:
    """A scored episode as the seed file keeps it: what the tables and the intervals read."""
    keep = ("house", "steps", "solved", "auc_30", "final_coverage_30", "chamfer_m", "distance", "fewest",
            "view_efficiency", "beats_ceiling", "normalized_auc_30", "coverage_5", "coverage_10")
    return [{k: r[k] for k in keep if k in r} for r in rows]


def check_settings(settings: dict[str, Any]) -> None:
    """A SeedsError if a variant's ``settings`` change what makes its seeds comparable with the
    generalist's (:data:`FIXED_SETTINGS`)."""
    fixed = sorted(set(settings) & set(FIXED_SETTINGS))
    if fixed:
        raise SeedsError(f"a variant may not set {', '.join(fixed)}: its seeds train the generalist's houses, "
                         "each with its own seed, for --env-steps")


def settings_tag(settings: dict[str, Any]) -> str:
    """A short name of a variant's settings for its training runs' directories ("" for none)."""
    if not settings:
        return ""
    return "_" + hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:8]


def run_seed(split: str, seed: int, env_steps: int = SEED_ENV_STEPS, out: str | Path = "results/seeds",
             results: str | Path = "docs/results/generalist", data_dir: str | None = None, workers: int = 0,
             progress: bool = True, max_houses: int = 0, settings: dict[str, Any] | None = None,
             weights: str | Path = DEFAULT_WEIGHTS, **overrides) -> Path:
    """Train ``seed`` for ``env_steps`` (resuming), pick, export and score it; its JSON's path.
    A seed already done with this budget and these settings on this dataset is not redone.
    ``settings``: a variant of the generalist's training (a table of
    :func:`scanrl.agents.runconfig.parse_settings`, such as ``{"replay_ratio": 0.25}``), recorded
    in the JSON; seeds of different settings are not one result. ``max_houses`` > 0 scores that
    many houses a group of each track (quick runs and tests; the file says so)."""
    if env_steps <= 0:
        raise ValueError(f"env_steps must be > 0, got {env_steps}")
    settings = dict(settings or {})
    check_settings(settings)
    path = seed_json(results, split, seed)
    info = versions(split)
    if path.exists():
        old = json.loads(path.read_text())
        if (old.get("budget_env_steps"), old.get("dataset_hash"), old.get("max_houses", 0),
                old.get("settings", {})) == (env_steps, info["dataset_version"]["dataset_hash"], max_houses, settings):
            rescore_seed(path)   # scored under an earlier protocol: its episodes say what the new one needs
            return path
    check_dataset(data_dir, split)
    protocol = Protocol()
    cfg = generalist_config(split, protocol, data_dir, seed=seed,
                            name=f"generalist_{split}_seed{seed}{settings_tag(settings)}", **overrides)
    cfg = with_settings(cfg, settings)
    tracks = (split, *EXTRA_TRACKS)
    scored = [h for t in tracks for g in track_episodes(t, max_houses=max_houses) for h in g.houses]
    prepare(list(dict.fromkeys(cfg.target_ids() + scored)), cfg.env, data_dir=data_dir, progress=progress)
    run = train(cfg, out=out, progress=progress, max_env_steps=env_steps)
    chosen, why = pick(cfg, run, split, protocol, data_dir, workers, progress)
    from scanrl.agents.onnx_export import export_onnx

    onnx = seed_onnx(weights, split, seed, settings)
    onnx.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(onnx) as tmp:
        export_onnx(chosen, tmp)
    scores = {}
    for t in tracks:
        # through the sensor it was trained with: the file has no card beside it to say so
        doc = score_track(str(onnx), t, max_houses=max_houses, workers=workers, progress=progress,
                          sensor=cfg.env.sensor)
        scores[t] = {"summary": doc["summary"], "stats": {k: v for k, v in doc["stats"].items() if k != "units"},
                     "curve": [round(c, 5) for c in doc["curve"]], "episodes": _compact(doc["episodes"])}
    episodes = read_episodes(run.run_dir / "episodes.csv")
    card = {**_card(cfg, run, split, onnx, minutes=None), "source_sha256": policy_digest(chosen), "kept": why}
    card["budget_env_steps"] = env_steps
    doc = {"seed": seed, "split": split, "budget_env_steps": env_steps, "max_houses": max_houses, "settings": settings,
           "protocol_version": PROTOCOL_VERSION, "dataset_hash": info["dataset_version"]["dataset_hash"],
           "env_steps": card["env_steps"], "episodes": card["episodes"], "wall_s": trained_seconds(run.run_dir),
           "machine": card["machine"], "onnx": onnx.name, "onnx_sha256": card["sha256"],
           "weights_sha256": weights_digest(onnx),
           "rebuild": rebuild_command(split, seed, env_steps, settings, results), "kept": why,
           "learning_curve": learning_curve(episodes), "greedy_checks": read_episodes(run.run_dir / "evals.csv"),
           "tracks": scores, "card": card}
    write_text(path, json.dumps(doc, indent=1) + "\n")
    return path


def rescore_seed(path: str | Path) -> bool:
    """Score the seed file ``path`` again under the current protocol, from the episodes it keeps
    (steps, solved, AUC and early coverage: what a ceiling is set against), so a protocol that
    changes only the ceilings needs neither the policy nor a new evaluation. The file keeps the
    protocol it was first scored under as ``rescored_from``. False (and the file untouched) where
    it is already of the current protocol."""
    path = Path(path)
    doc = json.loads(path.read_text())
    if doc.get("protocol_version") == PROTOCOL_VERSION:
        return False
    tracks = {}
    for t, old in doc["tracks"].items():
        rows, stats = scored_stats(old["episodes"], t)
        summary = {**old["summary"], **{m: stats["metrics"][m]["mean"]["value"] for m in METRICS_V2}}
        tracks[t] = {"summary": summary, "stats": {k: v for k, v in stats.items() if k != "units"},
                     "curve": old["curve"], "episodes": _compact(rows)}
    doc.update({"protocol_version": PROTOCOL_VERSION, "tracks": tracks,
                "rescored_from": doc.get("rescored_from", doc.get("protocol_version"))})
    write_text(path, json.dumps(doc, indent=1) + "\n")
    return True


def rescore_seeds(results: str | Path, split: str) -> list[Path]:
    """:func:`rescore_seed` for every finished seed under ``RESULTS/SPLIT/seeds/``; the files
    that changed."""
    return [p for p in sorted(seed_dir(results, split).glob("seed_*.json")) if rescore_seed(p)]


def load_seeds(results: str | Path, split: str) -> list[dict]:
    """The finished seeds of ``split``, by seed; a SeedsError if they were made with different
    budgets, datasets or protocols (they would not be one result)."""
    docs = [json.loads(p.read_text()) for p in sorted(seed_dir(results, split).glob("seed_*.json"))]
    docs.sort(key=lambda d: d["seed"])
    for field in (*COMPARABLE_FIELDS, "settings"):
        seen = {json.dumps(d.get(field, {} if field == "settings" else None), sort_keys=True) for d in docs}
        if len(seen) > 1:
            raise SeedsError(f"{seed_dir(results, split)}: the seeds differ in {field} ({sorted(seen)}): "
                             "train them all with one budget and settings on one dataset")
    return docs


def over_seeds(docs: list[dict], track: str, metric: str, reps: int = 2000, batch: int | None = None) -> dict[str, Any]:
    """The mean and IQM of ``metric`` on ``track`` over every seed and geometry (of ``batch``
    only, if given), with 95% stratified-bootstrap intervals (a geometry's unit: its mean over its
    houses and the seeds)."""
    strata = _strata(docs, track, metric, batch)
    return {"mean": stratified_interval(strata, mean, reps).as_dict(),
            "iqm": stratified_interval(strata, iqm, reps).as_dict()}


def _metrics_of(track: str) -> list[str]:
    """The protocol-2 metrics that say something on ``track``: all of them, but view efficiency
    only where episodes stop at a goal (gennbv's never do: it would be 0)."""
    goal = ranking_metric(track) == "view_efficiency"
    return [m for m in METRICS_V2 if goal or m != "view_efficiency"]


def _strata(docs: list[dict], track: str, metric: str, batch: int | None = None) -> dict[int, dict[str, float]]:
    """Per batch, each geometry's mean of ``metric`` over its houses and the seeds of ``docs``."""
    per_house: dict[str, list[float]] = {}
    for d in docs:
        for r in d["tracks"][track]["episodes"]:
            if batch is None or parse_house_id(r["house"]).batch == batch:
                per_house.setdefault(r["house"], []).append(float(r[metric]))
    return geometry_scores(per_house)


def comparison_rows(docs: list[dict], base: list[dict]) -> list[dict[str, Any]]:
    """Seeds of a variant (``docs``) against seeds of the generalist (``base``), per track and
    metric: the interval over each's seeds and geometries, and the probability that a geometry
    scores higher under the variant. A SeedsError if the two differ in budget, dataset or
    protocol (they are compared on settings alone)."""
    for field in COMPARABLE_FIELDS:
        if docs[0].get(field) != base[0].get(field):
            raise SeedsError(f"the seeds compared differ in {field} ({docs[0].get(field)} against "
                             f"{base[0].get(field)}): only their settings may differ")
    rows = []
    for t in (t for t in docs[0]["tracks"] if t in base[0]["tracks"]):
        for m in _metrics_of(t):
            rows.append({"track": t, "metric": m, "variant": over_seeds(docs, t, m)["mean"],
                         "base": over_seeds(base, t, m)["mean"],
                         "p_improvement": probability_of_improvement(_strata(docs, t, m), _strata(base, t, m))})
    return rows


def median_seed(docs: list[dict], split: str) -> dict:
    """The seed whose mean view efficiency on the split's track is the median (the lower of the
    two middle ones for an even count)."""
    if not docs:
        raise SeedsError(f"no finished {split} seeds")
    ve = sorted(docs, key=lambda d: (d["tracks"][split]["summary"]["view_efficiency"], d["seed"]))
    return ve[(len(ve) - 1) // 2]


def seed_rows(docs: list[dict], split: str) -> list[dict[str, Any]]:
    """One row a seed: env steps, wall time, and per track its ranking metric's mean with interval."""
    rows = []
    for d in docs:
        row = {"seed": d["seed"], "env_steps": d["env_steps"], "wall_s": d["wall_s"], "episodes": d["episodes"]}
        for t, sc in d["tracks"].items():
            for m in METRICS_V2:
                row[f"{t}_{m}"] = sc["stats"]["metrics"][m]["mean"]
            row[f"{t}_solved_ratio"] = sc["summary"]["solved_ratio"]
            row[f"{t}_auc_30"] = sc["summary"]["auc_30"]
        rows.append(row)
    return rows


def seeds_table(results: str | Path, split: str, against: str | Path | None = None) -> Path:
    """``RESULTS/seeds_SPLIT.md`` (and a PNG of the learning curves and the seeds' scores);
    ``against``: the results directory of other seeds (the generalist's, for a variant's table) to
    compare with, drawn in grey."""
    docs = load_seeds(results, split)
    base = load_seeds(against, split) if against is not None else []
    if against is not None and not base:
        raise SeedsError(f"{seed_dir(against, split)}: no finished seeds to compare with")
    if not docs:
        raise SeedsError(f"{seed_dir(results, split)}: no finished seeds (benchmark seeds --split {split})")
    lines = (_intro_lines(docs, split) + _seed_lines(docs, split) + _over_seeds_lines(docs)
             + _per_batch_lines(docs, split) + _spread_lines(docs, split)
             + (_comparison_lines(docs, base, against) if base else []))
    md = Path(results) / f"seeds_{split}.md"
    write_text(md, "\n".join(lines) + "\n")
    _plot(docs, split, Path(results) / f"seeds_{split}.png", base)
    return md


def _intro_lines(docs: list[dict], split: str) -> list[str]:
    lines = [f"# The generalist over training seeds, {split} split", "",
             f"{len(docs)} seed(s) ({', '.join(str(d['seed']) for d in docs)}), each trained "
             f"{docs[0]['budget_env_steps']:,} env steps on the {split} split's train houses of all 12 batches "
             f"(dataset `{docs[0]['dataset_hash'][:16]}...`, protocol {docs[0]['protocol_version']}), scored "
             "greedily. Intervals: 95% stratified bootstrap over geometries (strata: batches).", ""]
    if docs[0].get("settings"):
        lines += ["Settings changed from the generalist's: " + ", ".join(
            f"`{k} = {json.dumps(v)}`" for k, v in sorted(docs[0]["settings"].items())) + ".", ""]
    if docs[0].get("max_houses"):
        lines += [f"**Quick run: {docs[0]['max_houses']} house(s) a group of each track, not the whole track.**", ""]
    return lines


def _seed_lines(docs: list[dict], split: str) -> list[str]:
    """A row a seed: its budget, its wall time and each track's ranking metric with its interval."""
    tracks = list(docs[0]["tracks"])
    # the gennbv track never stops early: no episode of it is solved, and view efficiency says nothing there
    goals = [t for t in tracks if ranking_metric(t) == "view_efficiency"]
    head = "| seed | env steps | train wall | " + " | ".join(
        f"{t}: {'view efficiency' if t in goals else 'nAUC@30'}" for t in tracks) + \
        " | " + " | ".join(f"{t}: solved" for t in goals) + " |"
    lines = [head, "|" + "---|" * (3 + len(tracks) + len(goals))]
    complete = len(docs) == len(DEFAULT_SEEDS)
    med = median_seed(docs, split)
    for r, d in zip(seed_rows(docs, split), docs, strict=True):
        cells = [interval_text(r[f"{t}_{ranking_metric(t)}"], digits=3 if t in goals else 1) for t in tracks]
        solved = [f"{100 * r[f'{t}_solved_ratio']:.1f}%" for t in goals]
        mark = (" (median: what --ship ships)" if complete else " (median of those done)") if d is med else ""
        lines.append(f"| {d['seed']}{mark} | {r['env_steps']:,} | {r['wall_s'] / 60:.0f} min | " + " | ".join(cells)
                     + " | " + " | ".join(solved) + " |")
    return lines


def _over_seeds_lines(docs: list[dict]) -> list[str]:
    lines = ["", "Over all seeds (a geometry's unit: its mean over its houses and the seeds):", "",
             "| track | metric | mean [95% CI] | IQM [95% CI] |", "|---|---|---|---|"]
    for t in docs[0]["tracks"]:
        for m in _metrics_of(t):
            s = over_seeds(docs, t, m)
            digits = 1 if m == "normalized_auc_30" else 3
            lines.append(f"| {t} | {m} | {interval_text(s['mean'], digits=digits)} | "
                         f"{interval_text(s['iqm'], digits=digits)} |")
    return lines


def _per_batch_lines(docs: list[dict], split: str) -> list[str]:
    """Table 3's generalist column over the seeds."""
    lines = ["", f"Table 3's generalist column over the seeds: per batch of the {split} split's test houses, the "
                 "solved share and the view efficiency, mean [95% interval over the batch's geometries, a "
                 "geometry's unit its mean over its houses and the seeds]:", "",
             "| batch | solved | view efficiency |", "|---|---|---|"]
    held = {parse_house_id(r["house"]).batch for r in docs[0]["tracks"][split]["episodes"]}
    for b in (b for b in BATCHES if b in held):
        solved = over_seeds(docs, split, "solved", batch=b)["mean"]
        ve = over_seeds(docs, split, "view_efficiency", batch=b)["mean"]
        lines.append(f"| {b} | {interval_text(solved)} | {interval_text(ve)} |")
    return lines


def _spread_lines(docs: list[dict], split: str) -> list[str]:
    vals = [d["tracks"][split]["summary"]["view_efficiency"] for d in docs]
    if len(vals) < 2:
        return []
    return ["", f"Spread of the seeds' mean view efficiency on {split}: {min(vals):.3f}-{max(vals):.3f} "
                f"(standard deviation {statistics.stdev(vals):.3f})."]


def _comparison_lines(docs: list[dict], base: list[dict], against: str | Path) -> list[str]:
    lines = ["", f"Against the {len(base)} seed(s) of `{against}` (the same budget, dataset and protocol; "
                 "a geometry's unit: its mean over its houses and each's seeds). P(improvement): the chance "
                 "that a geometry scores higher with these seeds, ties a half, averaged over batches.", "",
             f"| track | metric | these {len(docs)} seed(s) | those {len(base)} | P(improvement) |",
             "|---|---|---|---|---|"]
    for r in comparison_rows(docs, base):
        digits = 1 if r["metric"] == "normalized_auc_30" else 3
        lines.append(f"| {r['track']} | {r['metric']} | {interval_text(r['variant'], digits=digits)} | "
                     f"{interval_text(r['base'], digits=digits)} | {r['p_improvement']:.2f} |")
    return lines


def _plot(docs: list[dict], split: str, path: Path, base: list[dict] = ()) -> None:
    # matplotlib: loaded only to draw a figure
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from scanrl.plots import save_figure

    # the steps an episode takes show whether training still shortens the scan once nearly every
    # episode is solved
    fig, (curve_ax, cov_ax, steps_ax, ve_ax) = plt.subplots(1, 4, figsize=(19, 4.2))
    # the seeds compared against in grey, drawn first (under these); these in colour
    styles = ([{"color": "0.65", "lw": 1, "label": "compared seeds" if k == 0 else None} for k in range(len(base))]
              + [{"label": f"seed {d['seed']}"} for d in docs])
    for d, style in zip([*base, *docs], styles, strict=True):
        lc = d["learning_curve"]
        x = [p["env_steps"] / 1000 for p in lc]
        for ax, key in ((curve_ax, "solved"), (cov_ax, "coverage"), (steps_ax, "steps")):
            ax.plot(x, [p[key] for p in lc], **style)
    for ax, what in ((curve_ax, "solved share of training episodes"), (cov_ax, "mean final coverage, training"),
                     (steps_ax, "mean steps of a training episode")):
        ax.set_xlabel("env steps (thousands)")
        ax.set_ylabel(what)
        ax.grid(alpha=0.3)
    curve_ax.legend(fontsize=8)
    colours = [f"C{k}" for k in range(len(docs))] + ["0.55"] * len(base)
    for k, (d, colour) in enumerate(zip([*docs, *base], colours, strict=True)):
        iv = d["tracks"][split]["stats"]["metrics"]["view_efficiency"]["mean"]
        ve_ax.errorbar([k], [iv["value"]], yerr=[[iv["value"] - iv["lo"]], [iv["hi"] - iv["value"]]], fmt="o",
                       capsize=4, color=colour)
    ve_ax.set_xticks(range(len(docs) + len(base)), [f"seed {d['seed']}" for d in docs]
                     + [f"({d['seed']})" for d in base])
    ve_ax.set_ylabel(f"view efficiency, {split} test houses (95% CI)")
    ve_ax.set_ylim(0, 1)
    ve_ax.axhline(1.0, color="k", lw=0.8, ls=":")
    ve_ax.grid(axis="y", alpha=0.3)
    fig.suptitle(f"The generalist over training seeds ({docs[0]['budget_env_steps']:,} env steps each)")
    fig.tight_layout()
    save_figure(fig, path, dpi=100)


def ship_median(results: str | Path, split: str, dest: str | Path = "assets/policies",
                expect: int = len(DEFAULT_SEEDS), weights: str | Path = DEFAULT_WEIGHTS) -> tuple[Path, Path]:
    """Ship the median seed's ONNX as ``dest/scanrl_SPLIT.onnx`` with its card, which lists every
    seed (``seeds``) with its scores and the interval over seeds; refused until ``expect`` seeds
    are done (a median of fewer is another claim). Shipping the file already there again (after
    a rescore, say) keeps the per-batch scores its card holds: they are that file's."""
    docs = load_seeds(results, split)
    if len(docs) < expect:
        raise SeedsError(f"{seed_dir(results, split)}: {len(docs)} of {expect} seeds finished; "
                         "train the rest first (benchmark seeds)")
    med = median_seed(docs, split)
    src = find_seed_onnx(med, results, weights)
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    onnx, card_path = dest / f"scanrl_{split}.onnx", dest / f"scanrl_{split}.json"
    same = onnx.exists() and card_path.exists() and policy_digest(onnx) == policy_digest(src)
    with atomic_path(onnx) as tmp:
        shutil.copyfile(src, tmp)
    card = dict(med["card"])
    # the seed's card names its own file (seed_K.onnx); the shipped one is the package's policy
    card.update(name=onnx.stem, file=onnx.name)
    card["kept"] = (f"the median of {len(docs)} seeds by view efficiency on the {split} track (seed {med['seed']}); "
                    f"within the seed, {med['kept']}")
    card["seeds"] = [{"seed": r["seed"], "env_steps": r["env_steps"], "wall_s": r["wall_s"],
                      **{k: v for k, v in r.items() if k.endswith(("view_efficiency", "normalized_auc_30"))}}
                     for r in seed_rows(docs, split)]
    card["over_seeds"] = {t: {m: over_seeds(docs, t, m) for m in ("view_efficiency", "normalized_auc_30")}
                          for t in docs[0]["tracks"]}
    card["protocol_version"] = docs[0]["protocol_version"]
    before = json.loads(card_path.read_text()) if same else {}
    card["scores"] = before.get("scores", {})
    if "scores_dataset_hash" in before:
        card["scores_dataset_hash"] = before["scores_dataset_hash"]
    write_text(card_path, json.dumps(card, indent=1) + "\n")
    return onnx, card_path


def seeds(split: str = "geometry", which: str = "0-4", env_steps: int = SEED_ENV_STEPS,
          out: str | Path = "results/seeds", results: str | Path = "docs/results/generalist",
          data_dir: str | None = None, workers: int = 0, progress: bool = True, max_houses: int = 0,
          on_seed=None, settings: dict[str, Any] | None = None, against: str | Path | None = None,
          weights: str | Path = DEFAULT_WEIGHTS, **overrides) -> Path:
    """Run every seed of ``which`` (a range such as ``0-4``) in turn, then the table (against
    the seeds under ``against``, if given); ``on_seed`` is called with each finished seed's JSON
    path (to commit it, say). The seeds' ONNX files go under ``weights``."""
    for s in parse_int_range(which, 0, 10**6, "seeds"):
        p = run_seed(split, s, env_steps, out, results, data_dir, workers, progress, max_houses, settings,
                     weights=weights, **overrides)
        print(f"seed {s}: {p}", flush=True)
        if on_seed is not None:
            on_seed(p)
    return seeds_table(results, split, against)
