"""Train/test splits of Houses3K, per batch, as shipped versioned files.

- ``random``: in each of the 5 texture sets, 5 house numbers are held out for testing, drawn
  independently per set, so a test house's geometry is usually seen in training with another
  set's textures (225 train / 25 test a batch).
- ``geometry``: the same 5 house numbers are held out in all 5 sets, so no test geometry is seen
  in training (225 / 25). Batch 6 holds out houses 19, 30, 37, 38 and 45, as the original did.
- ``gennbv``: the GenNBV protocol: test on batch 12, set A, houses 1-50; train on batches 1-5
  and batch 11 houses 1-6, set A.

The split files (``benchmark/splits/{random,geometry,gennbv}-v1.json``) are made once by
:func:`make_split` from :data:`SPLIT_SEED` and name the dataset version (the generator's
manifest hash of the full 3,000-house dataset at seed 0) they belong to.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from groundwork.atomic import write_text
from groundwork.seeding import rng_for
from houses3k.model.ids import BATCHES, N_BATCHES, N_HOUSES, SETS, HouseId, parse_house_id
from houses3k.release import RELEASED_DATASET, version_differences

SPLIT_DIR = Path(str(resources.files("benchmark") / "splits"))
SPLIT_VERSION = "v1"
SPLIT_SEED = 2019
KINDS = ("random", "geometry", "gennbv")
HELD_OUT = 5
#: the original geometry split of batch 6
BATCH6_GEOMETRY_TEST = (19, 30, 37, 38, 45)
#: the published dataset the splits are made for: generator version, seed, manifest hash of the
#: full dataset and the library versions that made it (houses3k.release)
DATASET_VERSION = RELEASED_DATASET


class SplitError(ValueError):
    """A split file that is missing, malformed or for another dataset version."""


@dataclass(frozen=True)
class Split:
    """``kind`` and ``batch`` (0 for the gennbv protocol); house ids for ``train`` and ``test``."""

    kind: str
    batch: int
    train: tuple[str, ...]
    test: tuple[str, ...]

    def geometries(self, part: str) -> set[str]:
        return {parse_house_id(h).geometry_key for h in getattr(self, part)}


def _ids(batch: int, set_: str, numbers) -> list[str]:
    return [str(HouseId(batch, set_, int(n))) for n in numbers]


def make_split(kind: str, batch: int = 0, seed: int = SPLIT_SEED) -> Split:
    """Build a split deterministically from ``seed`` (the shipped files hold the result)."""
    if kind == "gennbv":
        test = _ids(12, "A", range(1, 51))
        train = [h for b in range(1, 6) for h in _ids(b, "A", range(1, 51))] + _ids(11, "A", range(1, 7))
        return Split("gennbv", 0, tuple(train), tuple(test))
    if kind not in ("random", "geometry"):
        raise ValueError(f"unknown split kind {kind!r} (known: {', '.join(KINDS)})")
    if not 1 <= batch <= N_BATCHES:
        raise ValueError(f"batch must be 1..{N_BATCHES}, got {batch}")
    numbers = range(1, N_HOUSES + 1)
    held: dict[str, list[int]] = {}
    if kind == "geometry":
        if batch == 6:
            nums = list(BATCH6_GEOMETRY_TEST)
        else:
            nums = sorted(
                int(n) + 1 for n in rng_for(seed, "split", kind, batch).choice(N_HOUSES, HELD_OUT, replace=False)
            )
        held = {s: nums for s in SETS}
    else:
        for s in SETS:
            draw = rng_for(seed, "split", kind, batch, s).choice(N_HOUSES, HELD_OUT, replace=False)
            held[s] = sorted(int(n) + 1 for n in draw)
    test = [h for s in SETS for h in _ids(batch, s, held[s])]
    train = [h for s in SETS for h in _ids(batch, s, [n for n in numbers if n not in held[s]])]
    return Split(kind, batch, tuple(train), tuple(test))


def split_path(kind: str) -> Path:
    return SPLIT_DIR / f"{kind}-{SPLIT_VERSION}.json"


def write_split_files(out_dir: Path = SPLIT_DIR, dataset_version: dict | None = None) -> list[Path]:
    """(Re)write the shipped split files: once per split version, and for a new dataset version
    (the files name the dataset their houses are of); the suite checks the shipped files are
    exactly what this writes."""
    paths = []
    for kind in KINDS:
        batches = [0] if kind == "gennbv" else list(BATCHES)
        doc = {
            "split": kind,
            "split_version": SPLIT_VERSION,
            "seed": SPLIT_SEED,
            "dataset_version": dataset_version or DATASET_VERSION,
            "batches": {
                str(b): {"train": list(sp.train), "test": list(sp.test)}
                for b in batches
                for sp in [make_split(kind, b)]
            },
        }
        p = Path(out_dir) / f"{kind}-{SPLIT_VERSION}.json"
        write_text(p, json.dumps(doc, indent=1) + "\n")
        paths.append(p)
    return paths


def load_split(kind: str, batch: int | None = None, path: str | Path | None = None) -> Split:
    """The shipped split ``kind`` of ``batch``: required where the split has several (random and
    geometry: 1-12), optional where it has one (gennbv). Raises :class:`SplitError` naming the
    file if it is missing or malformed, or the batch is not in it."""
    p = Path(path) if path else split_path(kind)
    try:
        doc = json.loads(p.read_text())
    except FileNotFoundError:
        raise SplitError(f"{p}: split file missing") from None
    except json.JSONDecodeError as exc:
        raise SplitError(f"{p}: not valid JSON ({exc})") from None
    batches = doc.get("batches", {})
    if batch is None:
        if len(batches) != 1:
            raise SplitError(f"{p}: the {kind} split has {len(batches)} batches ({', '.join(batches) or 'none'}): "
                             f"name one, load_split({kind!r}, batch)")
        batch = int(next(iter(batches)))
    entry = batches.get(str(batch))
    if entry is None:
        raise SplitError(f"{p}: no batch {batch} (has {', '.join(doc.get('batches', {})) or 'none'})")
    try:
        train = tuple(str(parse_house_id(h)) for h in entry["train"])
        test = tuple(str(parse_house_id(h)) for h in entry["test"])
    except (KeyError, ValueError) as exc:
        raise SplitError(f"{p}: batch {batch}: {exc}") from None
    return Split(doc.get("split", kind), batch, train, test)


def split_info(kind: str) -> dict:
    """The split file's versions: split_version, seed and dataset_version."""
    doc = json.loads(split_path(kind).read_text())
    return {"split": kind, "split_version": doc["split_version"], "dataset_version": doc["dataset_version"]}


def check_dataset(data_dir: str | Path | None, kind: str) -> None:
    """Refuse a dataset directory whose manifest hash is not the one the split was made for
    (houses built in memory, ``data_dir`` None, are the generator's own and always match)."""
    if not data_dir:
        return
    manifest = Path(data_dir) / "manifest.json"
    try:
        doc = json.loads(manifest.read_text())
        have = doc["dataset_hash"]
    except FileNotFoundError:
        raise SplitError(
            f"{manifest}: missing (generate the dataset with `houses3k generate --out {data_dir}`)"
        ) from None
    except (json.JSONDecodeError, KeyError) as exc:
        raise SplitError(f"{manifest}: unreadable ({exc})") from None
    wanted = split_info(kind)["dataset_version"]
    want = wanted["dataset_hash"]
    if have != want:
        differ = version_differences(wanted.get("libraries", {}), doc.get("libraries", {}))
        if doc.get("generator_version") != wanted.get("generator_version"):
            differ.insert(
                0,
                f"generator {wanted.get('generator_version')} (published) vs "
                f"{doc.get('generator_version', 'unrecorded')} (here)",
            )
        why = (
            ("; versions that differ: " + ", ".join(differ))
            if differ
            else "; the generator and library versions match, so the seed, the settings or the files differ"
        )
        raise SplitError(
            f"{manifest}: dataset hash {have[:16]}... is not the {want[:16]}... the {kind} split was "
            f"made for: scores would not be comparable{why} (regenerate with the default seed and "
            "settings, with the libraries installed from constraints.txt)"
        )
