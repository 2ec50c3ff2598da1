"""Watertightness checks on exported files: reload the OBJ with trimesh, merge vertices ignoring
UV seams, and require a closed, consistently oriented volume."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from houses3k.house import NotWatertightError


def load_welded(obj_path: str | Path) -> trimesh.Trimesh:
    """The OBJ's surface as one trimesh with vertices merged across UV seams."""
    mesh = trimesh.load(str(obj_path), force="mesh", process=False, skip_materials=True)
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    return mesh


def verify_obj(obj_path: str | Path, expect_faces: int | None = None) -> dict:
    """Raise :class:`NotWatertightError` naming the file unless trimesh finds it watertight and
    a volume after reloading; returns the figures it checked."""
    mesh = load_welded(obj_path)
    facts = {"watertight": bool(mesh.is_watertight), "volume": bool(mesh.is_volume),
             "faces": int(len(mesh.faces)), "euler": int(mesh.euler_number)}
    if expect_faces is not None and facts["faces"] != expect_faces:
        raise NotWatertightError(f"{obj_path}: reloaded {facts['faces']} faces, wrote {expect_faces}")
    if not facts["watertight"]:
        raise NotWatertightError(f"{obj_path}: trimesh says not watertight after merging vertices")
    if not facts["volume"]:
        raise NotWatertightError(f"{obj_path}: trimesh says not a volume (orientation or winding)")
    if not np.isfinite(mesh.volume) or mesh.volume <= 0:
        raise NotWatertightError(f"{obj_path}: non-positive volume {mesh.volume}")
    return facts
