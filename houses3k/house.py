"""Building a house in memory: design -> tagged solid -> canonical watertight mesh -> textures.

:func:`build_geometry` makes the geometry shared by a geometry's 5 texture sets;
:func:`build_house` adds one set's textures. Neither touches the disk.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import manifold3d as m3d
import numpy as np

from houses3k.balconies import add_balcony
from houses3k.chimneys import add_chimney
from houses3k.design import HouseDesign, sample_design
from houses3k.doors import add_door
from houses3k.dormers import add_dormer
from houses3k.naming import HouseId, parse_house_id
from houses3k.porches import add_porch
from houses3k.roofs import add_roof
from houses3k.solids import Assembly
from houses3k.vocabulary import Vocabulary, load_vocabulary
from houses3k.walls import add_walls
from houses3k.windows import add_window

#: Materials in a fixed order: a triangle's material index points into this tuple.
MATERIALS = ("wall", "wall_alt", "roof", "trim", "frame", "sill", "shutter", "glass", "door",
             "garage_door", "plinth", "chimney", "floor", "column", "railing")

#: Vertex positions are rounded to this grid (m) so files and memory agree exactly.
QUANTUM_M = 1e-6


class NotWatertightError(RuntimeError):
    """A house failed a watertightness check (the message names the house and the check)."""


@dataclass
class Geometry:
    """The welded, canonical mesh of one geometry.

    ``vertices`` (V, 3) float64 metres, z up, ground at z = 0, footprint centred on the origin;
    ``faces`` (F, 3) int64 counter-clockwise seen from outside; ``face_material`` (F,) index into
    :data:`MATERIALS`; ``face_part`` (F,) the part each triangle comes from, numbered in
    canonical order (parts are manifold3d original ids, renumbered).
    """

    key: str
    design: HouseDesign
    vertices: np.ndarray
    faces: np.ndarray
    face_material: np.ndarray
    face_part: np.ndarray
    genus: int
    volume_m3: float
    area_m2: float
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """(3,) m subtracted from design coordinates to recentre the footprint on the origin."""

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(F, 3) unit normals."""
        tri = self.vertices[self.faces]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)

    @cached_property
    def face_areas(self) -> np.ndarray:
        tri = self.vertices[self.faces]
        return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) min and max corner in metres."""
        return np.stack([self.vertices.min(0), self.vertices.max(0)])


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
    for c in design.chimneys:
        add_chimney(asm, c)
    for b in design.balconies:
        add_balcony(asm, b)
    for d in design.dormers:
        add_dormer(asm, d)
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
    return uniq, tris, tri_mat, _rank_by_first_use(tri_part_raw), offset


def _rank_by_first_use(ids: np.ndarray) -> np.ndarray:
    """Renumber ``ids`` 0, 1, 2, ... in the order they first occur."""
    uniq, first = np.unique(ids, return_index=True)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[np.searchsorted(uniq, ids)]


class DetachedPartError(NotWatertightError):
    """The welded mesh has a second outward shell: a part that does not touch the house."""


def _one_shell(verts: np.ndarray, faces: np.ndarray, mats: np.ndarray, parts: np.ndarray, key: str):
    """The house as exactly one closed shell of the welded mesh.

    A shell facing inwards (negative volume) is a sealed pocket: air that no camera reaches,
    such as the gap under one roof's eave where it dips into a wing's roof. Its triangles are
    dropped, which fills it. Any second shell facing outwards is a detached part: an error.
    Shells are found on the welded mesh, by shared edges, never by manifold3d's component
    count, which joins shells that meet at a vertex.
    """
    labels = shell_labels(faces)
    vols = shell_volumes(verts, faces, labels)
    if len(vols) == 1:
        return verts, faces, mats, parts
    main = int(np.argmax(vols))
    detached = [i for i, v in enumerate(vols) if i != main and v >= 0]
    if detached:
        i = detached[0]
        box = verts[np.unique(faces[labels == i])]
        lo, hi = box.min(0), box.max(0)
        raise DetachedPartError(
            f"{key}: the house is {1 + len(detached)} separate bodies, expected one; a detached part of "
            f"{vols[i]:.3g} m^3 spans {np.round(hi - lo, 4).tolist()} m at z = {lo[2]:.3f} m")
    keep = labels == main
    faces, mats, parts = faces[keep], mats[keep], parts[keep]
    used = np.unique(faces)
    remap = np.full(len(verts), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return verts[used], remap[faces], mats, _rank_by_first_use(parts)


def _euler_genus(verts: np.ndarray, faces: np.ndarray) -> int:
    """Genus of one closed oriented shell from its Euler characteristic V - E + F = 2 - 2g."""
    edges = np.unique(np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1), axis=0)
    return (2 - (len(verts) - len(edges) + len(faces))) // 2


def closed_manifold_problem(faces: np.ndarray) -> str | None:
    """None if every edge of ``faces`` is shared by exactly two triangles with opposite
    directions (a closed, oriented 2-manifold once vertices are merged by position), else what
    is wrong."""
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    und = np.sort(directed, axis=1)
    _, counts = np.unique(und, axis=0, return_counts=True)
    if (counts != 2).any():
        return f"{int((counts != 2).sum())} edges not shared by exactly two triangles"
    _, dcounts = np.unique(directed, axis=0, return_counts=True)
    if (dcounts != 1).any():
        return f"{int((dcounts != 1).sum())} edges used twice in the same direction (inconsistent winding)"
    return None


def shell_labels(faces: np.ndarray) -> np.ndarray:
    """(F,) int64: the closed shell each triangle belongs to, triangles being joined when they
    share an edge (vertex indices already merged by position).

    This is trimesh's ``body_count`` rule. manifold3d's own component count is not used for the
    check: it can join shells that touch only at a vertex, so it counted one body where the
    welded mesh had several (an inside cavity, a detached sliver).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(faces)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    tri = np.tile(np.arange(n), 3)
    order = np.lexsort((edges[:, 1], edges[:, 0]))
    edges, tri = edges[order], tri[order]
    same = (edges[1:] == edges[:-1]).all(axis=1)
    a, b = tri[:-1][same], tri[1:][same]
    graph = coo_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(n, n))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def shell_volumes(vertices: np.ndarray, faces: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Signed volume (m^3) of each shell of :func:`shell_labels`: negative for a cavity (a
    shell facing inwards)."""
    tri = vertices[faces]
    six_v = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2]))
    return np.bincount(labels, weights=six_v) / 6.0


#: Tolerances (m) tried, in order, to repair pinches: parts that touch along an exact edge are
#: valid to manifold3d (distinct vertices at one position) but not once merged by position.
PINCH_REPAIR_M = (1e-5, 1e-4)


def build_geometry(batch: int, number: int, seed: int = 0, vocab: Vocabulary | None = None) -> Geometry:
    """Build and verify the geometry of ``BAT{batch}_*_HOUSE{number}`` (shared by sets A-E)."""
    vocab = vocab or load_vocabulary()
    key = f"BAT{batch}_HOUSE{number}"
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
    verts, faces, mats, parts = _one_shell(verts, faces, mats, parts, key)
    tri = verts[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    volume = float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0)
    return Geometry(key=key, design=design, vertices=verts, faces=faces, face_material=mats,
                    face_part=parts, genus=_euler_genus(verts, faces), volume_m3=volume,
                    area_m2=float(0.5 * np.linalg.norm(cross, axis=1).sum()), offset=offset)


@dataclass
class House:
    """One textured house in memory.

    ``geometry`` is shared with the other sets; ``uv`` (F, 3, 2) per-corner texture coordinates
    into ``texture`` (H, W, 3) uint8 sRGB, the house's atlas; ``face_chart`` (F,) the atlas chart
    of each triangle; ``paints`` names the paint of each
    material; ``meta`` the JSON-ready description written to ``meta.json``.
    """

    id: HouseId
    geometry: Geometry
    uv: np.ndarray
    texture: np.ndarray
    face_chart: np.ndarray
    paints: dict[str, str]
    meta: dict[str, Any] = field(default_factory=dict)

    def to_trimesh(self):
        """A textured ``trimesh.Trimesh`` (vertices split along UV seams)."""
        import trimesh
        from PIL import Image

        g = self.geometry
        corners = g.faces.reshape(-1)
        verts = g.vertices[corners]
        faces = np.arange(len(corners)).reshape(-1, 3)
        visual = trimesh.visual.TextureVisuals(uv=self.uv.reshape(-1, 2),
                                               image=Image.fromarray(self.texture))
        return trimesh.Trimesh(verts, faces, visual=visual, process=False)


def build_house(house_id: str | HouseId, seed: int = 0, detail: float | None = None, variant: int | None = None,
                vocab: Vocabulary | None = None, geometry: Geometry | None = None,
                texels_per_m: float | None = None, contrast: float | None = None,
                overrides: dict[str, dict[str, Any]] | None = None) -> House:
    """Build house ``house_id`` (e.g. ``"BAT6_SETA_HOUSE44"``) in memory, textured.

    The texture settings are those the dataset on disk has (:func:`houses3k.redesigns.texture_params`:
    a dataset's ``overrides``, else the adopted QC redesigns, else the defaults); ``detail``
    (scales texture variation), ``variant`` (re-seeds the textures) and ``contrast`` (fixed-size
    variation, dark tones lifted) replace them when given. ``geometry`` may be passed to reuse
    the geometry of another set.
    """
    from dataclasses import replace

    from houses3k.redesigns import texture_params
    from houses3k.textures import DEFAULT_TEXELS_PER_M, texture_house

    hid = house_id if isinstance(house_id, HouseId) else parse_house_id(house_id)
    vocab = vocab or load_vocabulary()
    params = texture_params(hid, seed, vocab, overrides)
    given = {"detail": detail, "variant": variant, "contrast": contrast}
    params = replace(params, **{k: v for k, v in given.items() if v is not None})
    if geometry is None:
        geometry = build_geometry(hid.batch, hid.number, seed, vocab)
    return texture_house(hid, geometry, vocab, seed=seed, detail=float(params.detail), variant=int(params.variant),
                         contrast=float(params.contrast), texels_per_m=texels_per_m or DEFAULT_TEXELS_PER_M)
