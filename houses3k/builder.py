"""Building a house in memory: design -> tagged solid -> canonical watertight mesh -> textures.

:func:`build_geometry` makes the geometry shared by a geometry's 5 texture sets;
:func:`build_house` adds one set's textures. Neither touches the disk.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Any

import manifold3d as m3d
import numpy as np

from houses3k.design.sampler import sample_design
from houses3k.mesh.assembly import Assembly
from houses3k.mesh.watertight import (
    NotWatertightError,
    closed_manifold_problem,
    one_shell,
    rank_by_first_use,
)
from houses3k.model.design import HouseDesign
from houses3k.model.house import Geometry, House
from houses3k.model.ids import HouseId, geometry_key, parse_house_id
from houses3k.model.materials import MATERIALS
from houses3k.model.vocabulary import Vocabulary, load_vocabulary
from houses3k.parts.balconies import add_balcony
from houses3k.parts.carports import add_carport
from houses3k.parts.chimneys import add_chimney
from houses3k.parts.doors import add_door
from houses3k.parts.dormers import add_dormer
from houses3k.parts.jetties import add_jetty
from houses3k.parts.loggias import add_loggia
from houses3k.parts.porches import add_porch
from houses3k.parts.roofs import add_roof
from houses3k.parts.walls import add_walls
from houses3k.parts.windows import add_window
from houses3k.texture.paint import DEFAULT_TEXELS_PER_M, texture_house
from houses3k.texture.redesigns import texture_params

#: Vertex positions are rounded to this grid (m) so files and memory agree exactly.
QUANTUM_M = 1e-6


def assemble(design: HouseDesign) -> tuple[m3d.Manifold, dict[int, str]]:
    """Union every part of ``design`` into one manifold; returns it and its id -> material map."""
    asm = Assembly()
    for vol in design.volumes:
        add_walls(asm, vol, design)
        add_roof(asm, vol)
    for o in design.openings:
        if o.kind in ("door", "garage"):
            covered = design.porch is not None and o.kind == "door"
            add_door(asm, o, covered)
        else:
            add_window(asm, o)
    if design.porch is not None:
        add_porch(asm, design.porch)
    for parts, add in ((design.chimneys, add_chimney), (design.balconies, add_balcony),
                       (design.dormers, add_dormer), (design.jetties, add_jetty),
                       (design.loggias, add_loggia), (design.carports, add_carport)):
        for part in parts:
            add(asm, part)
    return asm.solid(), asm.materials


def _canonical_mesh(solid: m3d.Manifold, materials: dict[int, str], key: str):
    mesh = solid.to_mesh64()
    verts = np.asarray(mesh.vert_properties, dtype=np.float64).reshape(len(np.asarray(mesh.vert_properties)), -1)[:, :3]
    tris = np.asarray(mesh.tri_verts, dtype=np.int64).reshape(-1, 3)
    merge_from = np.asarray(mesh.merge_from_vert, dtype=np.int64)
    if merge_from.size:
        remap = np.arange(len(verts))
        remap[merge_from] = np.asarray(mesh.merge_to_vert, dtype=np.int64)
        tris = remap[tris]
    run_index = np.asarray(mesh.run_index, dtype=np.int64)
    run_ids = np.asarray(mesh.run_original_id, dtype=np.int64)
    tri_run = np.repeat(np.arange(len(run_ids)), np.diff(run_index) // 3)  # run_index counts corners
    mat_lookup = {name: i for i, name in enumerate(MATERIALS)}
    try:
        run_mat = np.array([mat_lookup[materials[int(i)]] for i in run_ids], dtype=np.int64)
    except KeyError as exc:
        raise NotWatertightError(f"{key}: a triangle comes from an untagged part ({exc})") from None
    tri_mat = run_mat[tri_run]
    tri_part_raw = run_ids[tri_run]

    # Recentre the footprint; quantise so written files and memory hold the same numbers.
    lo, hi = verts.min(0), verts.max(0)
    offset = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    verts = verts - offset
    verts = np.round(verts / QUANTUM_M) * QUANTUM_M
    verts[np.abs(verts) < QUANTUM_M / 2] = 0.0   # no negative zeros in the files
    # Canonical order, independent of manifold's process-global id counter and of how many
    # houses a worker built before: vertices sorted by position, triangles by content.
    uniq, inverse = np.unique(verts, axis=0, return_inverse=True)
    tris = inverse.reshape(-1)[tris]
    keep = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    tris, tri_mat, tri_part_raw = tris[keep], tri_mat[keep], tri_part_raw[keep]
    roll = np.argmin(tris, axis=1)
    idx = (roll[:, None] + np.arange(3)[None, :]) % 3
    tris = np.take_along_axis(tris, idx, axis=1)
    order = np.lexsort((tris[:, 2], tris[:, 1], tris[:, 0], tri_mat))
    tris, tri_mat, tri_part_raw = tris[order], tri_mat[order], tri_part_raw[order]
    return uniq, tris, tri_mat, rank_by_first_use(tri_part_raw), offset


#: Tolerances (m) tried, in order, to repair pinches: parts that touch along an exact edge are
#: valid to manifold3d (distinct vertices at one position) but not once merged by position.
PINCH_REPAIR_M = (1e-5, 1e-4)


def build_geometry(batch: int, number: int, seed: int = 0, vocab: Vocabulary | None = None) -> Geometry:
    """Build and verify the geometry of ``BAT{batch}_*_HOUSE{number}`` (shared by sets A-E)."""
    vocab = vocab or load_vocabulary()
    key = geometry_key(batch, number)
    design = sample_design(vocab, batch, number, seed)
    solid, materials = assemble(design)
    status = solid.status()
    if status != m3d.Error.NoError:
        raise NotWatertightError(f"{key}: manifold3d status {status.name}, expected NoError")
    if solid.is_empty():
        raise NotWatertightError(f"{key}: the assembled solid is empty")
    verts, faces, mats, parts, offset = _canonical_mesh(solid, materials, key)
    problem = closed_manifold_problem(faces)
    for tol in PINCH_REPAIR_M:
        if problem is None:
            break
        solid = solid.simplify(tol)
        verts, faces, mats, parts, offset = _canonical_mesh(solid, materials, key)
        problem = closed_manifold_problem(faces)
    if problem is not None:
        raise NotWatertightError(f"{key}: merged by position, the mesh has {problem}")
    verts, faces, mats, parts = one_shell(verts, faces, mats, parts, key)
    return Geometry(key=key, design=design, vertices=verts, faces=faces, face_material=mats,
                    face_part=parts, offset=offset)


def build_house(house_id: str | HouseId, seed: int = 0, detail: float | None = None, variant: int | None = None,
                vocab: Vocabulary | None = None, geometry: Geometry | None = None,
                texels_per_m: float | None = None, contrast: float | None = None,
                overrides: dict[str, dict[str, Any]] | None = None) -> House:
    """Build house ``house_id`` (e.g. ``"BAT6_SETA_HOUSE44"``) in memory, textured.

    The texture settings are those the dataset on disk has (:func:`houses3k.texture.redesigns.texture_params`:
    a dataset's ``overrides``, else the adopted QC redesigns, else the defaults); ``detail``
    (scales texture variation), ``variant`` (re-seeds the textures) and ``contrast`` (heavier
    wear, dark tones lifted) replace them when given. ``geometry`` may be passed to reuse
    the geometry of another set.
    """
    hid = house_id if isinstance(house_id, HouseId) else parse_house_id(house_id)
    vocab = vocab or load_vocabulary()
    params = texture_params(hid, seed, vocab, overrides)
    given = {"detail": detail, "variant": variant, "contrast": contrast}
    params = replace(params, **{k: v for k, v in given.items() if v is not None})
    if geometry is None:
        geometry = build_geometry(hid.batch, hid.number, seed, vocab)
    return texture_house(hid, geometry, vocab, seed=seed, detail=float(params.detail), variant=int(params.variant),
                         contrast=float(params.contrast), texels_per_m=texels_per_m or DEFAULT_TEXELS_PER_M)
