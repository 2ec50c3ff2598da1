"""Writing one house's folder: the exporters of :mod:`houses3k.export.registry` (OBJ+MTL+atlas,
USD, ground-truth PLY), then ``meta.json`` last.

``meta.json`` records the sha256 and size of every other file, so a house is complete exactly
when its ``meta.json`` exists and the files match it; anything else is redone.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from groundwork.atomic import remove_stale_temps, sha256_file, write_text
from houses3k.export.obj import encode_texture
from houses3k.export.registry import ExportJob, formats, run_exporters
from houses3k.mesh.groundtruth import ground_truth_points
from houses3k.model.house import House
from houses3k.release import installed_versions

#: The mesh formats ``--formats`` chooses among (the optional exporters of the registry).
FORMATS = formats()


def dumps(data: Any) -> str:
    """Canonical JSON: sorted keys, fixed separators, newline at the end (byte-stable)."""
    return json.dumps(data, sort_keys=True, indent=1, separators=(",", ": ")) + "\n"


def write_house(house: House, out_dir: Path, formats: tuple[str, ...], gt=None,
                reload_check: bool = True) -> dict[str, Any]:
    """Write ``house`` under ``out_dir`` in its dataset folder; returns the written meta. With
    ``reload_check`` the written OBJ is loaded back and must be watertight and a volume."""
    folder = out_dir / house.id.relative_dir()
    folder.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(folder)
    stem = str(house.id)
    pts_nrm = gt if gt is not None else ground_truth_points(house.geometry, house.meta["seed"])
    job = ExportJob(house, folder, stem, encode_texture(house.texture), pts_nrm, reload_check=reload_check)
    written = run_exporters(job, tuple(formats))
    meta = dict(house.meta)
    meta["formats"] = sorted(formats)
    meta["libraries"] = installed_versions()
    meta["files"] = {p.name: {"sha256": sha256_file(p), "size": p.stat().st_size} for p in sorted(written)}
    write_text(folder / "meta.json", dumps(meta))
    return meta


def read_complete_meta(folder: Path, expect: dict[str, Any], check_hashes: bool = True) -> dict | None:
    """The house's meta if the folder holds a complete house made with the ``expect`` settings
    (generator version, seed, formats, texture settings, library versions) and every file
    matches; else None."""
    meta_path = folder / "meta.json"
    try:
        meta = json.loads(meta_path.read_text())
    except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError):
        return None
    for key, value in expect.items():
        if key == "texture":   # a meta leaves out a zero contrast (see houses3k.texture.paint)
            have = {"contrast": 0.0, **meta.get("texture", {})}
            if any(have.get(k) != v for k, v in value.items()):
                return None
        elif meta.get(key) != value:
            return None
    for name, info in meta.get("files", {}).items():
        p = folder / name
        try:
            if p.stat().st_size != info["size"]:
                return None
        except FileNotFoundError:
            return None
        if check_hashes and sha256_file(p) != info["sha256"]:
            return None
    return meta
