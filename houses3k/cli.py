"""The ``houses3k`` command: generate the dataset, preview a house, draw a gallery, check the
module files."""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from groundwork.atomic import write_text
from groundwork.cliargs import add_dataclass_args, add_execution_args, dataclass_from_args
from groundwork.command import Subcommand, add_subcommands, command_parser, run_command
from houses3k.model.ids import ALL_BATCHES, SETS
from houses3k.release import version_details

# Each subcommand imports what it runs when it runs: `--help` and the light commands start
# without loading the generator, the QC, torch or the env.


def _cmd_generate(ns: argparse.Namespace) -> int:
    from houses3k.dataset import GenerateConfig, generate

    cfg = dataclass_from_args(GenerateConfig, ns)
    cfg.format_tuple()
    cfg.house_ids()
    if cfg.workers < 0:
        raise ValueError(f"workers: must be 0 (all cores) or more, got {cfg.workers}")
    if cfg.executor not in ("local", "ray"):
        raise ValueError(f"executor: must be local or ray, got {cfg.executor!r}")
    counts: dict[str, int] = {}
    manifest = generate(cfg, counts)
    print(f"{manifest['houses']} houses in {cfg.out} (dataset hash {manifest['dataset_hash'][:16]}): "
          f"{counts['built']} built, {counts['skipped']} skipped as complete; "
          f"manifest: {Path(cfg.out) / 'manifest.json'}")
    return 0


def _cmd_show(ns: argparse.Namespace) -> int:
    from houses3k.builder import build_house
    from houses3k.gallery import render_house, save_png
    from houses3k.model.ids import parse_house_id

    hid = parse_house_id(ns.house_id)
    if ns.out.is_dir():   # a folder: the picture is named for the house
        ns.out = ns.out / f"{hid}.png"
    house = build_house(hid, seed=ns.seed)
    img = render_house(house, ns.width, ns.height, ns.azimuth, ns.elevation)
    save_png(img, ns.out)
    print(f"{hid}: {house.meta['style']['batch_style']}, {house.meta['style']['structure']}, "
          f"{house.meta['style']['roof']} roof, {house.meta['triangles']} triangles -> {ns.out}")
    return 0


def _cmd_gallery(ns: argparse.Namespace) -> int:
    from houses3k.gallery import contact_sheet, save_png, structure_sheet
    from houses3k.model.ids import parse_int_range, parse_set_range

    if ns.by == "structure":
        img = structure_sheet(seed=ns.seed)
        save_png(img, ns.out)
        print(f"structure types and hard parts x 4 sides, close views of the parts -> {ns.out}")
        return 0
    batches = parse_int_range(ns.batches, 1, 12, "batches")
    sets = parse_set_range(ns.sets)
    img = contact_sheet(batches, sets, lambda b: 44 if ns.house is None else ns.house, seed=ns.seed)
    save_png(img, ns.out)
    print(f"gallery of {len(batches)} batches x {len(sets)} sets -> {ns.out}")
    return 0


def _cmd_shapes(ns: argparse.Namespace) -> int:
    from houses3k.shapes.collection import generate_shapes

    if ns.workers < 0:
        raise ValueError(f"workers: must be 0 (all cores) or more, got {ns.workers}")
    manifest = generate_shapes(ns.out, ns.count, seed=ns.seed, workers=ns.workers, executor=ns.executor,
                               ray_address=ns.ray_address or None)
    families = ", ".join(f"{f} {n}" for f, n in manifest["families"].items() if n)
    print(f"{manifest['count']} shapes of seed {ns.seed} in {ns.out} (shapes hash {manifest['shapes_hash'][:16]}): "
          f"{families}; manifest: {Path(ns.out) / 'manifest.json'}")
    if ns.gallery:
        from houses3k.gallery import save_png
        from houses3k.shapes.gallery import shape_sheet

        save_png(shape_sheet(ns.out, manifest, texture_set=ns.texture_set), ns.gallery)
        print(f"contact sheet -> {ns.gallery}")
    return 0


def _cmd_qc(ns: argparse.Namespace) -> int:
    from houses3k.model.ids import parse_int_range, parse_set_range
    from houses3k.qc.campaign import run_qc
    from houses3k.qc.config import QCConfig

    if not Path(ns.out).is_dir():
        raise FileNotFoundError(f"dataset path {ns.out} does not exist (run `houses3k generate --out {ns.out}` first)")
    cfg = dataclass_from_args(QCConfig, ns)
    report = run_qc(Path(ns.out), cfg, seed=ns.seed, batches=parse_int_range(ns.batches, 1, 12, "batches"),
                    sets=parse_set_range(ns.sets), max_tries=ns.max_tries, workers=ns.workers,
                    progress=ns.progress, executor=ns.executor, ray_address=ns.ray_address or None,
                    controls=ns.controls)
    m = report.get("margins")
    controls = (f"; {m['controls_failed']} / {m['controls']} controls fail, resolving power "
                f"{m['resolving_power']:.2f}x" if m and m["resolving_power"] is not None else "")
    print(f"texture QC: {report['passed']} / {report['total']} houses pass; "
          f"{len(report['redesigned'])} sets redesigned{controls}; report: {Path(ns.out) / 'qc' / 'report.md'}")
    return 0


def _cmd_qc_house(ns: argparse.Namespace) -> int:
    from houses3k.qc.campaign import check_houses
    from houses3k.qc.config import QCConfig

    cfg = dataclass_from_args(QCConfig, ns)
    control = "flat_grey" if ns.flat_grey else (ns.control or "")
    rows = check_houses(ns.houses, cfg, seed=ns.seed, control=control, workers=ns.workers)
    for r in rows:
        subject = f"{r['house']} {control}" if control else r["house"]
        print(f"{subject}: {'pass' if r['passed'] else 'FAIL'}  registered {r['registered']}/{r['views']}, "
              f"SfM coverage {r['sfm_coverage']:.1%}, camera error {r['camera_error']:.4f}, {r['seconds']:.0f} s"
              + (f"  ({r['failure']})" if r['failure'] else ""))
    if ns.json is not None:
        from houses3k.version import GENERATOR_VERSION

        write_text(ns.json, json.dumps({"config": dataclasses.asdict(cfg), "seed": ns.seed,
                                        "generator_version": GENERATOR_VERSION, "control": control,
                                        "houses": rows}, indent=1) + "\n")
    return 0 if all(r["passed"] for r in rows) else 1


def _cmd_qc_rejudge(ns: argparse.Namespace) -> int:
    from houses3k.qc.campaign import rejudge
    from houses3k.qc.config import QCConfig

    report = rejudge(Path(ns.report_dir), dataclass_from_args(QCConfig, ns), workers=ns.workers,
                     progress=ns.progress)
    m = report.get("margins")
    controls = (f"; {m['controls_failed']} / {m['controls']} controls fail, resolving power "
                f"{m['resolving_power']:.2f}x" if m and m["resolving_power"] is not None else "")
    failing = [r["house"] for r in report["houses"] if not r["passed"]]
    print(f"texture QC judged again: {report['passed']} / {report['total']} houses pass{controls}; "
          f"report: {Path(ns.report_dir) / 'report.md'}")
    if failing:
        print(f"{len(failing)} house(s) fail now ({', '.join(failing[:5])}{', ...' if len(failing) > 5 else ''}): "
              "run `houses3k qc` on the dataset to redesign their sets")
    return 0 if not failing else 1


def _cmd_qc_publish(ns: argparse.Namespace) -> int:
    from houses3k.qc.report import publish_report

    written = publish_report(Path(ns.out) / "qc", Path(ns.to), pictures_per_batch=ns.pictures_per_batch)
    print(f"QC report of {ns.out} -> {ns.to} ({len(written)} pictures)")
    return 0


def _cmd_modules(ns: argparse.Namespace) -> int:
    from houses3k.model.vocabulary import load_vocabulary

    v = load_vocabulary(ns.dir)
    print(f"{v.root}: {len(v.structures)} structures, {len(v.roofs)} roofs, {len(v.windows)} windows, "
          f"{len(v.doors)} doors, {sum(len(p) for p in v.paints.values())} paints, {len(v.batches)} batches: OK")
    return 0


def _add_generate(g) -> None:
    """``houses3k generate`` and its options."""
    from houses3k.dataset import GenerateConfig  # the generator: loaded to build this parser only

    add_dataclass_args(g, GenerateConfig)
    g.set_defaults(func=_cmd_generate)


def _add_show(s) -> None:
    """``houses3k show`` and its options."""
    s.add_argument("house_id", help="e.g. BAT6_SETA_HOUSE44")
    s.add_argument("--out", type=Path, required=True, help="PNG file to write, or a folder (ID.png goes in it)")
    s.add_argument("--seed", type=int, default=0, help="dataset seed (default: 0)")
    s.add_argument("--width", type=int, default=640, help="image width in pixels (default: 640)")
    s.add_argument("--height", type=int, default=480, help="image height in pixels (default: 480)")
    s.add_argument("--azimuth", type=float, default=30.0, help="view azimuth in degrees (default: 30)")
    s.add_argument("--elevation", type=float, default=22.0, help="view elevation in degrees (default: 22)")
    s.set_defaults(func=_cmd_show)


def _add_shapes(c) -> None:
    """``houses3k shapes`` and its options."""
    c.add_argument("--out", type=Path, default=Path("out/shapes"), help="where the shapes go (default: out/shapes)")
    c.add_argument("--count", type=int, default=22, help="shapes 0..COUNT-1, the families in turn (default: 22)")
    c.add_argument("--seed", type=int, default=0, help="the set's seed (default: 0)")
    c.add_argument("--gallery", type=Path, default=None, help="also write a contact sheet of them to this PNG")
    c.add_argument("--texture-set", choices=tuple(SETS), default=None,
                   help="the contact sheet's shapes painted with this texture set, as the env's SHAPE_..._SET<X> "
                        "targets are (default: plain grey)")
    add_execution_args(c, executor=True)
    c.set_defaults(func=_cmd_shapes)


def _add_gallery(c) -> None:
    """``houses3k gallery`` and its options."""
    c.add_argument("--out", type=Path, required=True, help="PNG file to write")
    c.add_argument("--batches", default=ALL_BATCHES, help=f"batches shown, one a row (default: {ALL_BATCHES})")
    c.add_argument("--sets", default="A-E", help="texture sets shown, one a column (default: A-E)")
    c.add_argument("--house", type=int, default=None, help="geometry number shown (default: 44)")
    c.add_argument("--seed", type=int, default=0, help="dataset seed (default: 0)")
    c.add_argument("--by", choices=("batch", "structure"), default="batch",
                   help="batch: batches x sets (default); structure: every structure type and complex part "
                        "from four sides, the parts also close up")
    c.set_defaults(func=_cmd_gallery)


def _add_qc(q) -> None:
    """``houses3k qc`` and its options."""
    from houses3k.qc.config import QCConfig

    q.add_argument("--out", type=Path, required=True, help="the dataset directory (written by generate)")
    q.add_argument("--batches", default=ALL_BATCHES, help="batches checked")
    q.add_argument("--sets", default="A-E", help="texture sets checked")
    q.add_argument("--seed", type=int, default=0, help="dataset seed (default: 0)")
    q.add_argument("--max-tries", type=int, default=2, help="checks per set, redesigns included (default: 2)")
    q.add_argument("--controls", action="store_true",
                   help="also check the known-bad controls of 2 houses a batch (a patch of the atlas tiled at "
                        "0.5, 1 and 2 m, the atlas at a quarter of its contrast, flat grey) and report the margins")
    add_execution_args(q, executor=True)
    q.add_argument("--progress", action=argparse.BooleanOptionalAction, default=True)
    add_dataclass_args(q, QCConfig)
    q.set_defaults(func=_cmd_qc)


def _add_qc_house(h) -> None:
    """``houses3k qc-house`` and its options."""
    from houses3k.qc.config import QCConfig
    from houses3k.qc.controls import CONTROLS

    h.add_argument("houses", nargs="+", help="house ids, e.g. BAT5_SETC_HOUSE4")
    h.add_argument("--seed", type=int, default=0, help="dataset seed (default: 0)")
    h.add_argument("--control", choices=list(CONTROLS), default=None,
                   help="check this known-bad control of each house instead of its own textures")
    h.add_argument("--flat-grey", action="store_true", help="the untextured control (same as --control flat_grey)")
    add_execution_args(h)
    h.add_argument("--json", type=Path, default=None, help="also write the settings and results here")
    add_dataclass_args(h, QCConfig)
    h.set_defaults(func=_cmd_qc_house)


def _add_qc_rejudge(rj) -> None:
    """``houses3k qc-rejudge`` and its options."""
    from houses3k.qc.config import THRESHOLDS, QCConfig

    rj.add_argument("report_dir", type=Path, help="a directory holding report.json (e.g. docs/results/qc/controls)")
    add_execution_args(rj)
    rj.add_argument("--progress", action=argparse.BooleanOptionalAction, default=True)
    # only the thresholds: the settings that shaped the figures are the report's
    shaping = tuple(f.name for f in dataclasses.fields(QCConfig) if f.name not in THRESHOLDS)
    add_dataclass_args(rj, QCConfig, skip=shaping)
    rj.set_defaults(func=_cmd_qc_rejudge)


def _add_qc_publish(pub) -> None:
    """``houses3k qc-publish`` and its options."""
    pub.add_argument("--out", type=Path, required=True, help="the dataset directory the QC ran on")
    pub.add_argument("--to", type=Path, required=True, help="where the report goes (e.g. docs/results/qc)")
    pub.add_argument("--pictures-per-batch", type=int, default=1, help="sample pictures a batch (default: 1)")
    pub.set_defaults(func=_cmd_qc_publish)


def _add_modules(m) -> None:
    """``houses3k modules`` and its options."""
    m.add_argument("--dir", type=Path, default=None, help="module directory (default: assets/modules)")
    m.set_defaults(func=_cmd_modules)


#: houses3k's subcommands, in the order ``houses3k --help`` lists them
SUBCOMMANDS = (
    Subcommand("generate", "build houses and write OBJ/USD, ground truth and a manifest", _add_generate),
    Subcommand("show", "render a preview of one house", _add_show),
    Subcommand("gallery", "contact sheet: one house per batch (rows) and set (columns)", _add_gallery),
    Subcommand("shapes", "non-house solids (towers, domes, arches, bridges, blobs...): OBJ, ground truth, manifest",
               _add_shapes),
    Subcommand("qc", "texture QC: 108 circular views of 2 houses a set through pycolmap SfM", _add_qc),
    Subcommand("qc-house", "the texture QC of named houses (built in memory), no redesign: probe QC settings on "
                           "the houses that decide them", _add_qc_house),
    Subcommand("qc-rejudge", "judge a published QC report again under the current criteria (the texture figures "
                             "it lacks computed, no SfM run), rewriting it in place", _add_qc_rejudge),
    Subcommand("qc-publish", "copy a QC run's report for a repository: a picture a batch and every redesigned "
                             "house before and after, as JPEG", _add_qc_publish),
    Subcommand("modules", "validate the module files and summarise them", _add_modules),
)


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The ``houses3k`` parser: every subcommand's options, or with ``argv`` only those of the one
    it names (:func:`groundwork.command.add_subcommands`)."""
    p, sub = command_parser("houses3k", "Procedural Houses3K dataset.", version_details)
    add_subcommands(sub, SUBCOMMANDS, argv)
    return p


def main(argv: list[str] | None = None) -> int:
    # ModuleFileError is a ValueError; a missing or unwritable path an OSError
    return run_command("houses3k", build_parser, argv)


if __name__ == "__main__":
    sys.exit(main())
