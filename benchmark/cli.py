"""The ``benchmark`` command: runs (Table 3, the GenNBV protocol), splits, and the leaderboard."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from groundwork.cliargs import add_execution_args
from groundwork.command import Subcommand, add_subcommands, command_parser, run_command
from houses3k.model.ids import ALL_BATCHES, BATCHES

DEFAULT_DB = "results/leaderboard/leaderboard.sqlite"

# Each subcommand imports what it runs when it runs: `--help` and the light commands start
# without loading the generator, the QC, torch or the env.



def _version_details() -> str:
    from benchmark.protocol import version_details  # the protocol imports the env: only for --version

    return version_details()

def _cmd_run(ns) -> int:
    from benchmark import runs
    from benchmark.protocol import budget
    from houses3k.model.ids import parse_int_range

    b = budget(ns.budget, algo=ns.algo, **({"episodes": ns.episodes} if ns.episodes else {}))
    if ns.protocol == "gennbv":
        md = runs.run_gennbv(out=ns.out, policy=ns.policy, data_dir=ns.data_dir, workers=ns.workers,
                             houses=ns.houses, executor=ns.executor, ray_address=ns.ray_address or None,
                             budget=b)
    else:
        md = runs.run(ns.split, parse_int_range(ns.batches, 1, 12, "--batches"), b, out=ns.out,
                      data_dir=ns.data_dir, workers=ns.workers, executor=ns.executor,
                      ray_address=ns.ray_address or None, runs=ns.runs)
    print(open(md).read())
    print(f"-> {md}")
    return 0


def _cmd_prepare(ns) -> int:
    from benchmark.protocol import Protocol
    from benchmark.splits import load_split
    from houses3k.model.ids import parse_int_range
    from scanrl.target_store import TargetStore, prepare

    houses: list[str] = []
    for b in parse_int_range(ns.batches, 1, 12, "--batches"):
        sp = load_split(ns.split, b)
        houses += [h for part in ("train", "test") if ns.part in (part, "all") for h in getattr(sp, part)]
    houses = list(dict.fromkeys(houses))
    # the training and evaluation envs share the target settings: one store entry serves both
    built = prepare(houses, Protocol().env_config(ns.split, 1), data_dir=ns.data_dir, workers=ns.workers)
    print(f"{len(houses)} houses ready ({built} built now) in {TargetStore().root}")
    return 0


def _cmd_study(ns) -> int:
    from benchmark.runs.study import study

    md = study(out=ns.out, minutes=ns.minutes, snapshots=ns.snapshots, train_houses=ns.train_houses,
               test_houses=ns.test_houses, batch=ns.batch, candidates=ns.candidates, workers=ns.workers)
    print(open(md).read())
    print(f"-> {md}")
    return 0


def _cmd_generalist(ns) -> int:
    from benchmark.runs.generalist import generalist, rescore
    from houses3k.model.ids import parse_int_range

    batches = parse_int_range(ns.batches, 1, 12, "batches")
    if ns.table:
        from benchmark.runs.generalist import shipped_table

        md = shipped_table(ns.split, dest=ns.ship_to, results=ns.results)
    elif ns.rescore:
        md = rescore(ns.split, dest=ns.ship_to, results=ns.results, batches=batches, data_dir=ns.data_dir,
                     workers=ns.workers, train_eval_houses=ns.train_houses)
    else:
        md = generalist(ns.split, minutes=ns.minutes, out=ns.out, dest=ns.ship_to, results=ns.results,
                        batches=batches, data_dir=ns.data_dir, workers=ns.workers,
                        train_eval_houses=ns.train_houses, seed=ns.seed)
    print(open(md).read())
    print(f"-> {md}")
    return 0


def _cmd_difficulty(ns) -> int:
    from benchmark.runs.difficulty import difficulty
    from houses3k.model.ids import parse_int_range

    difficulty(ns.out, parse_int_range(ns.batches, 1, 12, "batches"), houses=ns.houses, seed=ns.seed,
               workers=ns.workers)
    print(open(f"{ns.out}/difficulty.md").read())
    return 0


def _cmd_splits(ns) -> int:
    from benchmark.splits import KINDS, load_split, split_info

    for kind in KINDS:
        info = split_info(kind)
        batches = [0] if kind == "gennbv" else BATCHES
        sizes = [(len(s.train), len(s.test)) for b in batches for s in [load_split(kind, b)]]
        train, test = sum(a for a, _ in sizes), sum(b for _, b in sizes)
        each = (f"{sizes[0][0]}/{sizes[0][1]} in each of {len(sizes)} batches, " if len(sizes) > 1
                and len(set(sizes)) == 1 else "")
        print(f"{kind:9s} {info['split_version']}: train/test {each}{train:,}/{test:,} in all; dataset "
              f"{info['dataset_version']['dataset_hash'][:16]}")
    return 0


def _limits(ns):
    from benchmark.leaderboard.scoring import Limits

    return Limits(wall_s=ns.time_limit, memory_bytes=int(ns.memory_limit_gb * 2**30), max_houses=ns.max_houses)


def _check_card(policy: str) -> None:
    """A card beside the submitted file (scanrl export writes one) must describe a policy the
    tracks can score: discrete actions over the benchmark's observation."""
    from benchmark.protocol import Protocol
    from scanrl.agents.policy_card import card_path, read_card

    card = read_card(policy)
    if card is None:   # the track fixes the env; a card would only let its fit be checked first
        print(f"{policy}: no card beside it: scored in the track's env, its fit checked by the first forward pass")
        return
    env = Protocol().env_config("geometry", 1)
    want = f"(N, {env.frame_stack}, {env.image_size}, {env.image_size}) uint8"
    if card.get("action_space") != env.action_space or card.get("observation", want) != want:
        raise ValueError(f"{card_path(policy)}: the card says {card.get('action_space')} actions over "
                         f"{card.get('observation')}; the tracks score {env.action_space} policies over {want}")


def _declared(ns) -> dict:
    """The training budget the submission declares: its card's, the flags given replacing it."""
    from benchmark.leaderboard.submission import budget_from_card, declared_budget
    from scanrl.agents.policy_card import read_card

    return {**budget_from_card(read_card(ns.policy)),
            **declared_budget(ns.env_steps, ns.train_wall_s, ns.hardware)}


def _row_line(row: dict) -> str:
    """One scored row in a line: its rank and ranking metric with the interval, then the paper's."""
    houses = f"{row['episodes']} house{'s' if row['episodes'] != 1 else ''}"
    paper = (f"solved {100 * row['solved_ratio']:.1f}%, AUC@30 {100 * row['auc_30']:.1f}%, "
             f"coverage@30 {100 * row['final_coverage_30']:.1f}%, {houses}")
    iv = row.get("interval")
    if not iv:
        return paper
    name = {"view_efficiency": "view efficiency", "normalized_auc_30": "normalized AUC@30"}[row["metric"]]
    scale, fmt = (1, "{:.3f}") if row["metric"] == "view_efficiency" else (1, "{:.1f}")
    v, lo, hi = (fmt.format(scale * iv[k]) for k in ("value", "lo", "hi"))
    few = ("" if row.get("interval_meaningful", True) else
           f" (an interval over {row['geometries']} geometries: too few to mean much, score 30 or more)")
    return f"rank {row['rank']}{' (tied)' if row.get('tied') else ''}, {name} {v} [{lo}, {hi}]{few}; {paper}"


def _cmd_submit(ns) -> int:
    from scanrl.agents.policy_card import policy_sensor
    from scanrl.sensors import check_sensor

    _check_card(ns.policy)
    declared = _declared(ns)
    if ns.sensor is not None:
        check_sensor(ns.sensor)
    sensor = ns.sensor or policy_sensor(ns.policy)   # the card's, which the service does not get
    if ns.server:
        from benchmark.leaderboard import client

        if not ns.token:
            raise ValueError("--server needs --token (ask the operator for one)")
        got = client.upload(ns.server, ns.token, ns.policy, ns.name, ns.track, {**declared, "sensor": sensor})
        print(f"submission {got['id']}: {got['status']}")
        if not ns.wait:
            return 0
        st = client.wait(ns.server, ns.token, got["id"])
        if st["status"] != "scored":
            print(f"{st['status']}: {st['reason']}")
            return 1
        row = next(r for r in client.leaderboard(ns.server, ns.track) if r["id"] == st["row"])
        print(f"row {row['id']} on the {ns.track} track: {_row_line(row)}")
        return 0
    from benchmark.leaderboard.ranking import table_text
    from benchmark.leaderboard.scoring import submit

    row = submit(ns.db, ns.policy, ns.name, ns.track, _limits(ns), ns.workers, declared=declared, sensor=sensor)
    print(f"accepted: row {row} on the {ns.track} track")
    if ns.baselines is not None:   # rows to compare with, on the same houses (a database holds each once)
        from benchmark.leaderboard.scoring import add_baselines

        named = {"players": tuple(ns.baselines)} if ns.baselines else {}   # none named: add_baselines' own
        add_baselines(ns.db, ns.track, limits=_limits(ns), workers=ns.workers, **named)
    print(table_text(ns.db, ns.track))
    return 0


def _cmd_serve(ns) -> int:
    from benchmark.leaderboard.server import serve

    runner_args = ["--time-limit", str(ns.time_limit), "--memory-limit-gb", str(ns.memory_limit_gb),
                   "--max-houses", str(ns.max_houses), "--lease-s", str(ns.lease_s)]
    print(f"leaderboard service on http://{ns.host}:{ns.port}/ ({ns.workers} runner(s), database {ns.db})",
          flush=True)
    serve(ns.db, host=ns.host, port=ns.port, runners=ns.workers, runner_args=runner_args, daily_limit=ns.daily_limit,
          max_bytes=int(ns.max_upload_mb * 2**20), rate_per_minute=ns.rate_limit)
    return 0


def _existing_db(given: str | None, create: bool = False) -> str:
    """The database a command reads: ``--db`` (made if missing where ``create``), else the default,
    which must exist: a mistyped or forgotten --db would otherwise make an empty one unseen."""
    from pathlib import Path

    db = given or DEFAULT_DB
    if not Path(db).exists() and not (create and given):
        raise FileNotFoundError(f"no leaderboard database at {db}: pass --db PATH (benchmark serve, submit and "
                                f"baselines make one{'; token add makes one at a --db given' if create else ''})")
    return db


def _cmd_token(ns) -> int:
    from benchmark.leaderboard import jobs

    ns.db = _existing_db(ns.db, create=ns.action == "add")
    con = jobs.open_db(ns.db)
    try:
        if ns.action == "add":
            print(jobs.add_token(con, ns.name))   # the token alone on stdout: only its digest is kept
        elif ns.action == "revoke":
            jobs.revoke_token(con, ns.name)
            print(f"revoked {ns.name}", file=sys.stderr)
        else:
            for t in jobs.list_tokens(con):
                print(t["name"])
    finally:
        con.close()
    return 0


def _cmd_db(ns) -> int:
    from benchmark.leaderboard.backup import backup, restore

    if ns.action == "backup":
        counts = backup(_existing_db(ns.db), ns.path)
        print(f"backed up {ns.db or DEFAULT_DB} to {ns.path}: " + ", ".join(f"{n} {t}" for t, n in counts.items()))
    else:
        counts = restore(ns.path, ns.db or DEFAULT_DB, force=ns.force)
        print(f"restored {ns.path} to {ns.db or DEFAULT_DB}: " + ", ".join(f"{n} {t}" for t, n in counts.items()))
    return 0


def _cmd_baselines(ns) -> int:
    from benchmark.leaderboard.ranking import table_text
    from benchmark.leaderboard.scoring import add_baselines

    add_baselines(ns.db, ns.track, tuple(ns.players), _limits(ns), ns.workers)
    print(table_text(ns.db, ns.track))
    return 0


#: what each track scores
TRACK_WHAT = {"geometry": "the geometry split's test houses (geometries never trained on), 25 a batch",
              "random": "the random split's test houses, 25 a batch",
              "gennbv": "batch 12 set A houses 1-50, GenNBV's protocol: 30 steps, no early stop",
              "hidden": "5 houses a batch of a dataset seed only the operator holds",
              "outside": "50 shapes that are not houses, of a shapes seed only the operator holds, and the Stanford "
                         "Bunny: never trained on"}


def _track_description(track: str) -> dict:
    """What ``benchmark tracks`` prints of ``track``: its houses, what they are, the metric it
    ranks by, and its env as the fields that differ from :class:`~scanrl.config.EnvConfig`'s
    defaults (the operator's tracks': but for their seeds, the operator's)."""
    from dataclasses import asdict, fields

    from benchmark.protocol import Protocol
    from benchmark.scoring.against_ceilings import ranking_metric
    from benchmark.tracks import OPERATOR_TRACKS, track_episodes, track_size
    from scanrl.config import EnvConfig

    protocol = Protocol()

    env = (protocol.env_config("random", 1) if track in OPERATOR_TRACKS
           else track_episodes(track, max_houses=1, protocol=protocol)[0].env)
    default, got = asdict(EnvConfig()), asdict(env)
    differs = {f.name: got[f.name] for f in fields(EnvConfig) if got[f.name] != default[f.name]}
    if track == "gennbv":
        terminal = "none (1.0: every episode runs its steps)"
    elif track == "outside":
        terminal = f"{protocol.terminal_default:g}"
        differs.pop("terminal_coverage", None)
    else:
        low = ", ".join(str(b) for b in protocol.low_batches("random" if track == "hidden" else track))
        terminal = f"{protocol.terminal_default:g}, {protocol.terminal_low:g} on batches {low}"
        differs.pop("terminal_coverage", None)
    return {"track": track, "houses": track_size(track), "what": TRACK_WHAT[track],
            "ranking_metric": ranking_metric(track), "env_id": "ScanRL-v0", "max_episode_steps": env.max_steps,
            "terminal_coverage": terminal, "env": differs}


def _cmd_tracks(ns) -> int:
    from benchmark.tracks import TRACKS

    docs = [_track_description(t) for t in TRACKS]
    if ns.json:
        print(json.dumps(docs, indent=1))
        return 0
    for d in docs:
        print(f"{d['track']}: {d['houses']} houses, {d['what']}; ranked by {d['ranking_metric']}")
        print(f"  env: gymnasium.make('{d['env_id']}', max_episode_steps={d['max_episode_steps']}, config=...), "
              f"terminal coverage {d['terminal_coverage']}; the config EnvConfig's defaults but "
              + ", ".join(f"{k} = {v}" for k, v in d["env"].items()))
    return 0


def _add_tracks(t) -> None:
    t.add_argument("--json", action="store_true", help="print the tracks as JSON")
    t.set_defaults(func=_cmd_tracks)


def _cmd_leaderboard(ns) -> int:
    from benchmark.leaderboard.ranking import api_rows, table_text

    ns.db = _existing_db(ns.db)
    if ns.json:
        print(json.dumps(api_rows(ns.db, ns.track), indent=1))
    else:
        print(table_text(ns.db, ns.track))
    if ns.html:
        from benchmark.leaderboard.html import write_html

        print(f"-> {write_html(ns.db, ns.html)}")
    return 0


def _add_run(r) -> None:
    from scanrl.agents import registry

    r.add_argument("--split", choices=("random", "geometry"), default="geometry")
    r.add_argument("--batches", default=ALL_BATCHES, help="batches trained and scored")
    r.add_argument("--budget", choices=("paper", "small"), default="small")
    r.add_argument("--episodes", type=int, default=None, help="override the budget's training episodes")
    r.add_argument("--algo", choices=registry.names("discrete"), default="dqn",
                   help="training algorithm (ppo: as GenNBV trained; use another --out than a dqn run's)")
    r.add_argument("--protocol", choices=("paper", "gennbv"), default="paper")
    r.add_argument("--policy", default=None, help="gennbv: score this policy (.onnx or .zip) as Scan-RL (default: "
                                                  "train one with --budget "
                        "on the protocol's train houses)")
    r.add_argument("--houses", type=int, default=0, help="gennbv: score the first N test houses only (0 = all 50)")
    r.add_argument("--out", default="results/benchmark", help="where the per-batch result files and tables go")
    r.add_argument("--runs", default=None, help="training runs directory (default: OUT/runs); apart from --out, "
                                               "OUT holds only the per-batch result files")
    add_execution_args(r, workers_help="evaluation processes", executor=True, data_dir=True)
    r.set_defaults(func=_cmd_run)


def _add_prepare(pr) -> None:
    pr.add_argument("--split", choices=("random", "geometry"), default="geometry")
    pr.add_argument("--batches", default=ALL_BATCHES, help="batches whose houses are built")
    pr.add_argument("--part", choices=("train", "test", "all"), default="all")
    add_execution_args(pr, data_dir=True)
    pr.set_defaults(func=_cmd_prepare)


def _add_study(st) -> None:
    st.add_argument("--out", default="results/study", help="runs, curves and the table")
    st.add_argument("--minutes", type=float, default=8.0, help="training wall time per candidate")
    st.add_argument("--snapshots", type=int, default=4, help="policy snapshots scored per candidate")
    st.add_argument("--train-houses", type=int, default=20, help="training houses of the batch")
    st.add_argument("--test-houses", type=int, default=10, help="held-out houses (unseen geometries)")
    st.add_argument("--batch", type=int, default=1, help="geometry-split batch the houses come from")
    st.add_argument("--candidates", nargs="+", default=None, help="default: all")
    add_execution_args(st, workers_help="evaluation processes")
    st.set_defaults(func=_cmd_study)


def _add_generalist(g) -> None:
    from benchmark.runs.generalist import DEFAULT_MINUTES, TRAIN_EVAL_HOUSES

    g.add_argument("--split", choices=("random", "geometry"), default="geometry")
    g.add_argument("--minutes", type=float, default=DEFAULT_MINUTES, help="training wall time, all runs together")
    g.add_argument("--seed", type=int, default=0, help="training seed")
    g.add_argument("--out", default="results/generalist", help="training runs directory")
    g.add_argument("--ship-to", default="assets/policies", help="where scanrl_SPLIT.onnx and its card go")
    g.add_argument("--results", default="docs/results/generalist", help="per-batch scores and the table")
    g.add_argument("--batches", default=ALL_BATCHES, help="batches scored")
    g.add_argument("--train-houses", type=int, default=TRAIN_EVAL_HOUSES, help="train houses scored a batch")
    add_execution_args(g, workers_help="evaluation processes", data_dir=True)
    g.add_argument("--rescore", action="store_true",
                   help="no training: score the policy shipped in --ship-to on the released dataset")
    g.add_argument("--table", action="store_true",
                   help="no training, no scoring: the table of the batches scored (its ceiling columns against the "
                        "current protocol's ceilings)")
    g.set_defaults(func=_cmd_generalist)


def _cmd_seeds(ns) -> int:
    from benchmark.runs.seeds import seeds, seeds_table, ship_median

    if ns.ship:
        onnx, card = ship_median(ns.results, ns.split, dest=ns.ship_to, weights=ns.weights)
        print(f"{onnx}: shipped, the median seed ({card.name} beside it lists every seed)")
        return 0
    if ns.rescore:
        from benchmark.protocol import PROTOCOL_VERSION
        from benchmark.runs.seeds import rescore_seeds

        for p in rescore_seeds(ns.results, ns.split):
            print(f"{p}: rescored under protocol {PROTOCOL_VERSION}")
    from scanrl.agents.runconfig import parse_settings

    md = seeds_table(ns.results, ns.split, ns.against) if ns.table or ns.rescore else seeds(
        ns.split, ns.seeds, ns.env_steps, out=ns.out, results=ns.results, data_dir=ns.data_dir, workers=ns.workers,
        max_houses=ns.max_houses, settings=parse_settings(ns.set or []), against=ns.against, weights=ns.weights)
    print(open(md).read())
    print(f"-> {md}")
    return 0


def _add_seeds(s) -> None:
    from benchmark.runs.seeds import DEFAULT_WEIGHTS, SEED_ENV_STEPS

    s.add_argument("--split", choices=("random", "geometry"), default="geometry")
    s.add_argument("--seeds", default="0-4", help="training seeds, such as 0-4 or 0,3")
    s.add_argument("--env-steps", type=int, default=SEED_ENV_STEPS, help="env steps each seed trains")
    s.add_argument("--out", default="results/seeds", help="training runs directory")
    s.add_argument("--results", default="docs/results/generalist", help="the seeds' JSON go under "
                                                                         "RESULTS/SPLIT/seeds/")
    s.add_argument("--weights", default=DEFAULT_WEIGHTS, help="the seeds' ONNX files go under WEIGHTS/SPLIT/ "
                                                              "(outside the repository: only shipped policies are "
                                                              "committed)")
    s.add_argument("--max-houses", type=int, default=0, help="score only this many houses a group (quick runs)")
    s.add_argument("--set", action="append", default=None, metavar="KEY=VALUE",
                   help="a variant: change a training setting from the generalist's (repeatable; TOML values, "
                        "such as replay_ratio=0.25 or dqn.learning_rate=3e-4); give it its own --results")
    s.add_argument("--against", default=None, metavar="RESULTS",
                   help="compare with the seeds under RESULTS/SPLIT/seeds (a variant against the generalist's: "
                        "docs/results/generalist)")
    s.add_argument("--table", action="store_true", help="no training: tabulate the seeds that are done")
    s.add_argument("--rescore", action="store_true", help="no training: score the finished seeds again under the "
                                                          "current protocol from the episodes they keep, then tabulate")
    s.add_argument("--ship", action="store_true", help="no training: ship the median seed to --ship-to")
    s.add_argument("--ship-to", default="assets/policies", help="where scanrl_SPLIT.onnx and its card go")
    add_execution_args(s, workers_help="evaluation processes", data_dir=True)
    s.set_defaults(func=_cmd_seeds)


def _add_difficulty(df) -> None:
    df.add_argument("--out", default="results/difficulty", help="where the table and curves go")
    df.add_argument("--batches", default="7-10", help="batches measured")
    df.add_argument("--houses", type=int, default=4, help="houses a batch, spread over its 50 geometries")
    df.add_argument("--seed", type=int, default=7, help="dataset seed the houses are drawn from")
    add_execution_args(df)
    df.set_defaults(func=_cmd_difficulty)


def _points(share: float | None) -> str:
    """A coverage difference (a share) in percentage points, or "none"."""
    return "none" if share is None else f"{100 * share:+.2f} points"


def _cmd_ceiling(ns) -> int:
    import shutil

    from benchmark.scoring.ceilings import CEILING_DIR, compute_ceilings
    from benchmark.tracks import OPERATOR_TRACKS, operator_ceilings_path

    operators = ns.track in OPERATOR_TRACKS
    if ns.ship and operators:
        raise ValueError(f"the {ns.track} track's ceilings stay with the operator: they are never shipped")
    if ns.out is None:
        # an operator's track's go where the service reads them: the operator's folder
        ns.out = str(operator_ceilings_path(ns.track).parent) if operators else "results/ceilings"
    doc = compute_ceilings(ns.track, ns.out, beam=ns.beam, workers=ns.workers, executor=ns.executor,
                           ray_address=ns.ray_address or None, max_houses=ns.max_houses, data_dir=ns.data_dir)
    rows, s = list(doc["houses"].values()), doc["summary"]
    solved = [r["fewest"] for r in rows if r["fewest"] is not None]
    print(f"{ns.track}: {len(rows)} houses; fewest steps {min(solved, default=0)}-{max(solved, default=0)} "
          f"({len(solved)} reachable, {s['proven']} of {s['searched']} searched proven), ceiling AUC@30 "
          f"{100 * min(r['auc_30'] for r in rows):.1f}-{100 * max(r['auc_30'] for r in rows):.1f}%; reachable share "
          f"{100 * s['reachable_share_min']:.2f}% at the least; fused minus union coverage: "
          f"{_points(s['search_max_excess'])} at most in the searches, {_points(s['walk_excess_min'])} to "
          f"{_points(s['walk_excess_max'])} on random walks -> {ns.out}/{ns.track}.json")
    if ns.ship:
        CEILING_DIR.mkdir(parents=True, exist_ok=True)
        shutil.copy(f"{ns.out}/{ns.track}.json", CEILING_DIR / f"{ns.track}.json")
        print(f"shipped -> {CEILING_DIR / (ns.track + '.json')}")
    if operators:
        from groundwork.atomic import write_text

        target, made = operator_ceilings_path(ns.track), Path(ns.out) / f"{ns.track}.json"
        if target.resolve() != made.resolve():
            write_text(target, made.read_text())
        print(f"the service reads them from {target}")
    return 0


def _add_ceiling(c) -> None:
    from benchmark.scoring.ceilings import CEILING_BEAM
    from benchmark.tracks import TRACKS

    c.add_argument("--track", choices=TRACKS, required=True)
    c.add_argument("--out", default=None, help="per-house results and the track's file (default: results/ceilings; "
                                               "the hidden and outside tracks': where the service reads "
                                               "them, ~/.config/houses3k/ceilings or "
                                               "$HOUSES3K_<TRACK>_CEILINGS's folder)")
    c.add_argument("--beam", type=int, default=CEILING_BEAM, help="the searches' beam width (the protocol's)")
    c.add_argument("--max-houses", type=int, default=0, help="houses per group (0 = the whole track)")
    c.add_argument("--ship", action="store_true", help="copy the track's file into the package (benchmark/ceilings)")
    add_execution_args(c, executor=True, data_dir=True)
    c.set_defaults(func=_cmd_ceiling)


def _add_splits(s) -> None:
    s.set_defaults(func=_cmd_splits)


def _add_limits(q) -> None:
    """A scored submission's database, track and limits (submit, baselines)."""
    from benchmark.tracks import TRACKS

    q.add_argument("--db", default=DEFAULT_DB, help=f"the leaderboard database, made if missing "
                                                   f"(default: {DEFAULT_DB})")
    q.add_argument("--track", choices=TRACKS, required=True)
    q.add_argument("--time-limit", type=float, default=3600.0, help="evaluation wall seconds")
    q.add_argument("--memory-limit-gb", type=float, default=16.0, help="evaluation address space (GiB)")
    q.add_argument("--max-houses", type=int, default=0, help="houses per group (0 = the whole track)")
    add_execution_args(q, workers_help="evaluation processes")


def _add_submit(u) -> None:
    u.add_argument("policy", help="an .onnx file (observation in, action out)")
    u.add_argument("--name", required=True)
    u.add_argument("--server", default=None, help="a leaderboard service's URL (default: score it here)")
    u.add_argument("--token", default=None, help="your token for --server")
    u.add_argument("--wait", action="store_true", help="--server: follow the submission until it is scored")
    u.add_argument("--env-steps", default=None, help="declare the env steps it was trained for (default: its "
                                                     "card's, else not declared)")
    u.add_argument("--train-wall-s", default=None, help="declare its training wall time in seconds (default: its "
                                                        "card's, else not declared)")
    u.add_argument("--hardware", default=None, help="declare what it was trained on, e.g. '1x H100, 16 cores' "
                                                    "(default: its card's machine, else not declared)")
    u.add_argument("--sensor", default=None,
                   help="what the policy sees through, one of scanrl.sensors.SENSORS (default: its card's env's, "
                        "else gray)")
    u.add_argument("--baselines", nargs="*", default=None, metavar="NAME",
                   help="here: also score these baselines (none named: circ27, random, infogain, oracle) on the same "
                        "houses into --db, to compare with (a quick local score: --max-houses 1 --baselines --db "
                        "results/quick.sqlite)")
    _add_limits(u)
    u.set_defaults(func=_cmd_submit)


def _add_serve(sv) -> None:
    sv.add_argument("--db", default=DEFAULT_DB, help=f"the leaderboard database, made if missing "
                                                    f"(default: {DEFAULT_DB})")
    sv.add_argument("--host", default="127.0.0.1", help="address to listen on")
    sv.add_argument("--port", type=int, default=8000, help="port to listen on")
    sv.add_argument("--workers", type=int, default=1, help="job runners, each scoring one submission at a time")
    sv.add_argument("--time-limit", type=float, default=3600.0, help="seconds to check and score one submission")
    sv.add_argument("--memory-limit-gb", type=float, default=16.0, help="address space of an evaluation (GiB)")
    sv.add_argument("--max-houses", type=int, default=0, help="houses per group (0 = the whole track)")
    sv.add_argument("--daily-limit", type=int, default=10, help="submissions per token in 24 hours")
    sv.add_argument("--rate-limit", type=int, default=120, help="requests per token a minute (0: no limit); "
                    "over it: 429 with Retry-After")
    sv.add_argument("--lease-s", type=float, default=30.0, help="a dead runner's job is claimed again after this")
    sv.add_argument("--max-upload-mb", type=float, default=64.0, help="largest .onnx accepted (MiB)")
    sv.set_defaults(func=_cmd_serve)


def _add_token(tk) -> None:
    tk.add_argument("action", choices=("add", "list", "revoke"))
    tk.add_argument("name", nargs="?", default="")
    tk.add_argument("--db", default=None, help=f"the leaderboard database (default: {DEFAULT_DB}, which must exist; "
                                               "a --db given is made if missing)")
    tk.set_defaults(func=_cmd_token)


def _add_db(d) -> None:
    d.add_argument("action", choices=("backup", "restore"), help="backup: copy the database while the service runs; "
                   "restore: make a backup the database")
    d.add_argument("path", help="backup: the copy to write; restore: the backup to read")
    d.add_argument("--db", default=None, help=f"the leaderboard database (default: {DEFAULT_DB})")
    d.add_argument("--force", action="store_true", help="restore: replace a database that is there (stop the "
                                                         "service first)")
    d.set_defaults(func=_cmd_db)


def _add_baselines(b) -> None:
    b.add_argument("--players", nargs="+", default=["circ27", "random", "infogain", "oracle"],
                   help="baselines scored")
    _add_limits(b)
    b.set_defaults(func=_cmd_baselines)


def _add_leaderboard(lb) -> None:
    from benchmark.tracks import TRACKS

    lb.add_argument("--db", default=None, help=f"the leaderboard database (default: {DEFAULT_DB}; it must exist)")
    lb.add_argument("--track", choices=TRACKS, default=None)
    lb.add_argument("--html", default=None, help="write a static, sortable page here")
    lb.add_argument("--json", action="store_true")
    lb.set_defaults(func=_cmd_leaderboard)


#: benchmark's subcommands, in the order ``benchmark --help`` lists them
SUBCOMMANDS = (
    Subcommand("run", "train and score Scan-RL per batch (Table 3), or the GenNBV protocol", _add_run),
    Subcommand("prepare", "build and store every house of a split once, so resets are file reads", _add_prepare),
    Subcommand("study", "learning curves of the training candidates on a fixed multi-house set", _add_study),
    Subcommand("generalist", "train one Scan-RL policy on every batch's train houses, ship it as ONNX and score it "
                             "per batch (Table 3's trained column); resumable", _add_generalist),
    Subcommand("seeds", "train the generalist with several seeds at one env-step budget, score each against "
                        "the ceilings (one JSON a seed, resumable), tabulate; --ship the median", _add_seeds),
    Subcommand("difficulty", "steps Circ-27, the oracle and information gain need, per batch", _add_difficulty),
    Subcommand("splits", "show the shipped split files and their versions", _add_splits),
    Subcommand("ceiling", "the best any discrete policy can do on every house of a track (resumable)", _add_ceiling),
    Subcommand("submit", "validate, score and record an ONNX policy (here, or on --server)", _add_submit),
    Subcommand("serve", "run the leaderboard as an HTTP service with a job queue", _add_serve),
    Subcommand("token", "API tokens of the leaderboard service", _add_token),
    Subcommand("db", "back up the leaderboard database while the service runs, or restore a backup", _add_db),
    Subcommand("baselines", "score and record the non-learned baselines on a track", _add_baselines),
    Subcommand("leaderboard", "print the leaderboard (or write --html / --json)", _add_leaderboard),
    Subcommand("tracks", "the leaderboard's tracks: their houses, metric and the env each is scored in", _add_tracks),
)


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The ``benchmark`` parser: every subcommand's options, or with ``argv`` only those of the
    one it names (:func:`groundwork.command.add_subcommands`)."""
    p, sub = command_parser("benchmark", "Houses3K next-best-view benchmark.", _version_details)
    add_subcommands(sub, SUBCOMMANDS, argv)
    return p


def main(argv=None) -> int:
    # SubmissionError, LeaderboardError, SplitError and ServiceError are ValueErrors
    return run_command("benchmark", build_parser, argv)


if __name__ == "__main__":
    sys.exit(main())
