"""The style vocabulary: loads and validates the modular asset definitions in ``assets/modules``.

Every module file is plain TOML. Each top-level table is one module (a window style, a roof
shape, a batch ...). Validation names the file, the key and the problem, so a broken module
file fails before any house is built::

    ModuleFileError: assets/modules/windows.toml: [sash].width_m: expected [min, max] within
    0.2..8.0 with min <= max, got [1.2, 0.8]
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any, Callable

import tomllib

from houses3k.model.ids import ALL_BATCHES, BATCHES, N_BATCHES, parse_set_key

#: Default location of the module files: ``assets/modules`` at the repository root.
#: The module vocabulary the package ships: ``houses3k/modules`` (in a checkout a link to
#: ``assets/modules``, the files' source; in a wheel the files themselves).
DEFAULT_MODULES_DIR = Path(str(resources.files("houses3k") / "modules")).resolve()

WALL_PATTERNS = {"brick", "siding", "stucco", "stone", "board_batten", "shingle", "timber", "panel"}
ROOF_PATTERNS = {"clay_tile", "roof_shingle", "slate", "metal_seam", "membrane", "gravel"}
OTHER_PATTERNS = {"painted_wood", "wood", "concrete", "planks", "glass"}
ROOF_SHAPES = {"gable", "hip", "pyramid", "shed", "flat", "mansard", "gambrel"}
PAINT_GROUPS = {"wall": WALL_PATTERNS, "roof": ROOF_PATTERNS,
                "trim": {"painted_wood", "wood"}, "door": {"painted_wood", "wood"},
                "plinth": {"concrete", "stone", "brick"}, "floor": {"planks"}, "glass": {"glass"}}


class ModuleFileError(ValueError):
    """A module file is missing, unreadable or holds a bad value (the message names which)."""


Check = Callable[[Any], Any]


def _num(lo: float, hi: float, integer: bool = False) -> Check:
    def check(v: Any) -> Any:
        ok_type = isinstance(v, int) if integer else isinstance(v, (int, float))
        if isinstance(v, bool) or not ok_type or not lo <= v <= hi:
            kind = "an integer" if integer else "a number"
            raise ValueError(f"expected {kind} within {lo}..{hi}, got {v!r}")
        return v if integer else float(v)
    return check


def _range(lo: float, hi: float, integer: bool = False) -> Check:
    def check(v: Any) -> Any:
        if (not isinstance(v, list) or len(v) != 2
                or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v)
                or (integer and any(not isinstance(x, int) for x in v))
                or not lo <= v[0] <= v[1] <= hi):
            raise ValueError(f"expected [min, max] within {lo}..{hi} with min <= max, got {v!r}")
        return [int(x) for x in v] if integer else [float(x) for x in v]
    return check


def _bool(v: Any) -> bool:
    if not isinstance(v, bool):
        raise ValueError(f"expected true or false, got {v!r}")
    return v


def _text(v: Any) -> str:
    if not isinstance(v, str) or not v.strip():
        raise ValueError(f"expected a non-empty string, got {v!r}")
    return v


def _one_of(choices: set[str]) -> Check:
    def check(v: Any) -> str:
        if v not in choices:
            raise ValueError(f"expected one of {', '.join(sorted(choices))}, got {v!r}")
        return v
    return check


_HEX = re.compile(r"^#[0-9a-fA-F]{6}$")


def _color(v: Any) -> str:
    if not isinstance(v, str) or not _HEX.match(v):
        raise ValueError(f"expected a colour like \"#a5482c\", got {v!r}")
    return v.lower()


def _colors(v: Any) -> list[str]:
    if not isinstance(v, list) or not v:
        raise ValueError(f"expected a non-empty list of colours, got {v!r}")
    return [_color(c) for c in v]


# Field specs per file: name -> (check, default). A default of ``...`` means required.
_SPECS: dict[str, dict[str, tuple[Check, Any]]] = {
    "walls": {
        "storey_height_m": (_range(2.2, 4.5), ...), "plinth_height_m": (_range(0.0, 1.5), ...),
        "band": (_bool, ...), "corner_boards": (_bool, ...), "cornice": (_bool, ...),
        "upper_alt": (_bool, ...)},
    "roofs": {
        "shape": (_one_of(ROOF_SHAPES), ...), "pitch_deg": (_range(0, 70), ...),
        "fascia_m": (_range(0.05, 0.6), ...), "thickness_m": (_range(0.1, 0.6), ...),
        "parapet_m": (_range(0.0, 1.5), [0.0, 0.0]), "lower_pitch_deg": (_range(0, 85), [0.0, 0.0]),
        "lower_height_m": (_range(0.0, 4.0), [0.0, 0.0])},
    "dormers": {
        "roof": (_one_of({"gable", "shed"}), ...), "width_m": (_range(0.6, 5.0), ...),
        "height_m": (_range(0.8, 3.0), ...), "pitch_deg": (_range(5, 60), ...)},
    "windows": {
        "width_m": (_range(0.2, 8.0), ...), "height_m": (_range(0.2, 4.0), ...),
        "frame_m": (_num(0.02, 0.3), ...), "recess_m": (_num(0.04, 0.4), ...),
        "mullions": (_range(0, 8, integer=True), ...), "transoms": (_range(0, 8, integer=True), ...),
        "sill": (_bool, ...), "shutters": (_bool, ...), "bay": (_bool, ...)},
    "doors": {
        "width_m": (_range(0.6, 6.0), ...), "height_m": (_range(1.8, 3.5), ...),
        "frame_m": (_num(0.02, 0.3), ...), "recess_m": (_num(0.04, 0.4), ...),
        "leaves": (_num(1, 2, integer=True), ...), "panels": (_num(0, 8, integer=True), ...),
        "glazed": (_bool, ...), "garage": (_bool, ...),
        "canopy": (_one_of({"none", "flat", "gable"}), ...)},
    "trims": {
        "width_m": (_num(0.02, 0.5), None), "height_m": (_num(0.02, 1.0), None),
        "projection_m": (_num(0.0, 0.5), ...)},
    "chimneys": {
        "width_m": (_range(0.2, 2.0), ...), "depth_m": (_range(0.2, 2.0), ...),
        "above_ridge_m": (_range(0.2, 3.0), ...), "cap_m": (_num(0.0, 0.3), ...),
        "round": (_bool, ...)},
    "balconies": {
        "width_m": (_range(0.8, 8.0), ...), "depth_m": (_range(0.5, 3.0), ...),
        "slab_m": (_num(0.08, 0.5), ...), "railing_height_m": (_num(0.5, 1.5), ...),
        "balusters": (_bool, ...)},
    "columns": {
        "width_m": (_range(0.08, 0.8), ...), "sides": (_num(4, 32, integer=True), ...),
        "taper": (_num(0.3, 1.0), ...), "base": (_bool, ...)},
    "porches": {
        "layout": (_one_of({"front", "wraparound", "portico"}), ...),
        "roof": (_one_of({"shed", "flat", "gable"}), ...), "depth_m": (_range(0.8, 5.0), ...),
        "width": (_range(0.0, 1.0), ...), "deck_m": (_range(0.0, 1.2), ...),
        "railing": (_bool, ...), "wrap": (_one_of({"right", "either"}), "right")},
    "carports": {
        "width_m": (_range(2.0, 8.0), ...), "length_m": (_range(2.0, 10.0), ...),
        "height_m": (_range(2.0, 4.0), ...), "roof_m": (_num(0.08, 0.5), ...),
        "post_m": (_num(0.08, 0.5), ...), "back_wall": (_bool, ...)},
    "loggias": {
        "width_m": (_range(1.0, 8.0), ...), "depth_m": (_range(0.6, 4.0), ...),
        "balusters": (_bool, ...), "railing_height_m": (_num(0.5, 1.5), ...)},
    "jetties": {
        "projection_m": (_range(0.1, 1.5), ...), "beam_m": (_num(0.05, 0.5), ...)},
}

_WING_SPEC: dict[str, tuple[Check, Any]] = {
    "side": (_one_of({"front", "back", "left", "right"}), ...),
    "align": (_one_of({"start", "centre", "end"}), ...),
    "width": (_range(0.0, 1.0), ...), "depth": (_range(0.0, 1.5), ...),
    "storeys": (_range(-3, 3, integer=True), ...), "level": (_num(0.0, 2.0), 0.0),
    "kind": (_one_of({"wing", "garage", "tower"}), "wing"),
}

# Batches refer to modules of other files by name; checked after all files load.
_BATCH_REFS = {"structures": "structures", "walls": "walls", "roofs": "roofs",
               "windows": "windows", "doors": "doors", "porches": "porches",
               "dormers": "dormers", "chimneys": "chimneys", "balconies": "balconies",
               "columns": "columns", "carports": "carports", "loggias": "loggias", "jetties": "jetties"}
#: The complex parts a batch may leave out (it then has none of them).
_OPTIONAL_REFS = {"carports", "loggias", "jetties"}
_BATCH_PAINTS = {"wall_paints": "wall", "roof_paints": "roof", "trim_paints": "trim",
                 "door_paints": "door", "plinth_paints": "plinth", "floor_paints": "floor",
                 "glass_paints": "glass"}


_REDESIGN_SPEC: dict[str, tuple[Check, Any]] = {
    "seed": (_num(0, 2 ** 63 - 1, integer=True), 0), "detail": (_num(0.1, 50.0), 1.0),
    "variant": (_num(0, 10_000, integer=True), 0), "contrast": (_num(0.0, 10.0), 0.0),
    "tries": (_num(1, 100, integer=True), 1), "reason": (_text, "")}


def _validate_fields(where: str, table: Any, spec: dict[str, tuple[Check, Any]]) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise ModuleFileError(f"{where}: expected a table, got {table!r}")
    unknown = sorted(set(table) - set(spec))
    if unknown:
        raise ModuleFileError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(spec))})")
    out: dict[str, Any] = {}
    for key, (check, default) in spec.items():
        if key not in table:
            if default is ...:
                raise ModuleFileError(f"{where}.{key}: missing (required)")
            out[key] = default
            continue
        try:
            out[key] = check(table[key])
        except ValueError as exc:
            raise ModuleFileError(f"{where}.{key}: {exc}") from None
    return out


def _weights(where: str, v: Any, known: dict[str, Any], allow_none: bool) -> dict[str, float]:
    if not isinstance(v, dict) or not v:
        raise ModuleFileError(f"{where}: expected a table of weights like {{ name = 1 }}, got {v!r}")
    out: dict[str, float] = {}
    for name, w in v.items():
        if name != "none" and name not in known:
            raise ModuleFileError(f"{where}: unknown module {name!r} (known: {', '.join(sorted(known))})")
        if name == "none" and not allow_none:
            raise ModuleFileError(f"{where}: 'none' is not allowed here")
        if isinstance(w, bool) or not isinstance(w, (int, float)) or w <= 0:
            raise ModuleFileError(f"{where}.{name}: expected a positive weight, got {w!r}")
        out[name] = float(w)
    return out


@dataclass(frozen=True)
class Vocabulary:
    """All module definitions, validated. Each attribute maps module name -> its fields."""

    root: Path
    structures: dict[str, dict[str, Any]]
    walls: dict[str, dict[str, Any]]
    roofs: dict[str, dict[str, Any]]
    dormers: dict[str, dict[str, Any]]
    windows: dict[str, dict[str, Any]]
    doors: dict[str, dict[str, Any]]
    trims: dict[str, dict[str, Any]]
    chimneys: dict[str, dict[str, Any]]
    balconies: dict[str, dict[str, Any]]
    columns: dict[str, dict[str, Any]]
    porches: dict[str, dict[str, Any]]
    carports: dict[str, dict[str, Any]]
    loggias: dict[str, dict[str, Any]]
    jetties: dict[str, dict[str, Any]]
    paints: dict[str, dict[str, dict[str, Any]]]
    batches: dict[int, dict[str, Any]]
    #: (seed, batch, set) -> the texture QC's adopted redesign: detail, variant, contrast, tries, reason
    redesigns: dict[tuple[int, int, str], dict[str, Any]] = field(default_factory=dict)


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ModuleFileError(f"{path}: module file is missing") from None
    except tomllib.TOMLDecodeError as exc:
        raise ModuleFileError(f"{path}: not valid TOML: {exc}") from None


def load_vocabulary(root: str | os.PathLike[str] | None = None) -> Vocabulary:
    """Load and validate every module file under ``root`` (default :data:`DEFAULT_MODULES_DIR`,
    or the ``HOUSES3K_MODULES`` environment variable). Raises :class:`ModuleFileError`."""
    root = Path(root or os.environ.get("HOUSES3K_MODULES") or DEFAULT_MODULES_DIR)
    return _load_cached(root.resolve())


def _load_modules(root: Path) -> dict[str, dict[str, dict[str, Any]]]:
    """The module tables of ``_SPECS`` (roofs, walls, windows, ...), each field checked."""
    tables: dict[str, dict[str, dict[str, Any]]] = {}
    for name, spec in _SPECS.items():
        path = root / f"{name}.toml"
        data = _read_toml(path)
        if not data:
            raise ModuleFileError(f"{path}: defines no modules")
        tables[name] = {key: _validate_fields(f"{path}: [{key}]", val, spec) for key, val in data.items()}
    return tables


def _load_structures(root: Path) -> dict[str, dict[str, Any]]:
    """structures.toml: the house plans, each with its wings."""
    path = root / "structures.toml"
    structures: dict[str, dict[str, Any]] = {}
    for key, val in _read_toml(path).items():
        where = f"{path}: [{key}]"
        if not isinstance(val, dict):
            raise ModuleFileError(f"{where}: expected a table, got {val!r}")
        spec = {"description": (_text, ...), "wing": (lambda v: v, []),
                "min_storeys": (_num(1, 4, integer=True), 1), "force_porch": (_bool, False)}
        entry = _validate_fields(where, val, spec)
        if not isinstance(entry["wing"], list):
            raise ModuleFileError(f"{where}.wing: expected [[{key}.wing]] tables")
        entry["wing"] = [_validate_fields(f"{where}.wing[{i}]", w, _WING_SPEC)
                         for i, w in enumerate(entry["wing"])]
        structures[key] = entry
    return structures


def _load_paints(root: Path) -> dict[str, dict[str, dict[str, Any]]]:
    """paints.toml: the paints of every group, none empty."""
    path = root / "paints.toml"
    paints: dict[str, dict[str, dict[str, Any]]] = {g: {} for g in PAINT_GROUPS}
    for group, entries in _read_toml(path).items():
        if group not in PAINT_GROUPS:
            raise ModuleFileError(f"{path}: [{group}]: unknown paint group (known: {', '.join(sorted(PAINT_GROUPS))})")
        for key, val in entries.items():
            spec = {"pattern": (_one_of(PAINT_GROUPS[group]), ...), "colors": (_colors, ...),
                    "accent": (_color, ...), "scale_m": (_num(0.005, 5.0), ...)}
            paints[group][key] = _validate_fields(f"{path}: [{group}.{key}]", val, spec)
    for group, entries in paints.items():
        if not entries:
            raise ModuleFileError(f"{path}: no paints in group [{group}]")
    return paints


def _check_batch_paints(where: str, entry: dict[str, Any], paints: dict[str, dict[str, dict[str, Any]]]) -> None:
    """A batch's paint lists name known paints of their groups, with enough wall paints."""
    for attr, group in _BATCH_PAINTS.items():
        v = entry[attr]
        if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
            raise ModuleFileError(f"{where}.{attr}: expected a list of paint names, got {v!r}")
        for name in v:
            if name not in paints[group]:
                raise ModuleFileError(f"{where}.{attr}: unknown {group} paint {name!r} "
                                      f"(known: {', '.join(sorted(paints[group]))})")
    if len(set(entry["wall_paints"])) < 6:
        raise ModuleFileError(f"{where}.wall_paints: needs at least 6 distinct paints "
                              f"(5 texture sets take distinct ones, plus an accent)")


def _load_batches(root: Path, tables: dict[str, dict[str, dict[str, Any]]], structures: dict[str, dict[str, Any]],
                  paints: dict[str, dict[str, dict[str, Any]]]) -> dict[int, dict[str, Any]]:
    """batches.toml: every batch's sizes, its weighted choices of modules and its paints, each
    reference checked against the modules, structures and paints it names."""
    path = root / "batches.toml"
    batches: dict[int, dict[str, Any]] = {}
    raw = _read_toml(path)
    for b in BATCHES:
        if str(b) not in raw:
            raise ModuleFileError(f"{path}: [{b}]: batch {b} is missing (batches {ALL_BATCHES} are required)")
    for key, val in raw.items():
        where = f"{path}: [{key}]"
        if not key.isdigit() or int(key) not in BATCHES:
            raise ModuleFileError(f"{where}: batch keys must be 1..{N_BATCHES}")
        spec: dict[str, tuple[Check, Any]] = {
            "name": (_text, ...), "description": (_text, ...),
            "storeys": (_range(1, 4, integer=True), ...), "width_m": (_range(4.0, 40.0), ...),
            "depth_m": (_range(4.0, 30.0), ...), "overhang_m": (_range(0.0, 2.5), ...),
            "window_spacing_m": (_range(1.2, 8.0), ...)}
        spec.update({k: (lambda v: v, {"none": 1} if k in _OPTIONAL_REFS else ...)
                     for k in list(_BATCH_REFS) + list(_BATCH_PAINTS)})
        entry = _validate_fields(where, val, spec)
        for attr, ref in _BATCH_REFS.items():
            known = structures if ref == "structures" else tables[ref]
            entry[attr] = _weights(f"{where}.{attr}", entry[attr], known,
                                    allow_none=attr in {"porches", "dormers", "chimneys", "balconies"} | _OPTIONAL_REFS)
        _check_batch_paints(where, entry, paints)
        batches[int(key)] = entry
    return batches


def _load_redesigns(root: Path) -> dict[tuple[int, int, str], dict[str, Any]]:
    """texture_redesigns.toml, if present: the texture QC's adopted fixes (see houses3k.qc), by
    (dataset seed, batch, set)."""
    path = root / "texture_redesigns.toml"
    redesigns: dict[tuple[int, int, str], dict[str, Any]] = {}
    if path.exists():
        for key, val in _read_toml(path).items():
            where = f"{path}: [{key}]"
            try:
                batch, set_ = parse_set_key(key)
            except ValueError:
                raise ModuleFileError(f"{where}: keys name a batch and texture set, like BAT9_SETB") from None
            entry = _validate_fields(where, val, _REDESIGN_SPEC)
            redesigns[(entry["seed"], batch, set_)] = entry
    return redesigns


@lru_cache(maxsize=4)
def _load_cached(root: Path) -> Vocabulary:
    if not root.is_dir():
        raise ModuleFileError(f"{root}: module directory does not exist")
    tables = _load_modules(root)
    structures = _load_structures(root)
    paints = _load_paints(root)
    batches = _load_batches(root, tables, structures, paints)
    return Vocabulary(root=root, structures=structures, paints=paints, batches=batches,
                      redesigns=_load_redesigns(root), **tables)  # type: ignore[arg-type]
