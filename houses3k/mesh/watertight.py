"""Watertight and one-body checks of a house's mesh: every edge shared by two triangles in
opposite directions, exactly one closed shell (sealed pockets filled, detached parts refused),
its genus, and the reload of an exported OBJ by trimesh."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


class NotWatertightError(RuntimeError):
    """A house failed a watertightness check (the message names the house and the check)."""


def rank_by_first_use(ids: np.ndarray) -> np.ndarray:
    """Renumber ``ids`` 0, 1, 2, ... in the order they first occur."""
    uniq, first = np.unique(ids, return_index=True)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[np.searchsorted(uniq, ids)]


class DetachedPartError(NotWatertightError):
    """The welded mesh has a second outward shell: a part that does not touch the house."""


def one_shell(verts: np.ndarray, faces: np.ndarray, mats: np.ndarray, parts: np.ndarray, key: str):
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
    return verts[used], remap[faces], mats, rank_by_first_use(parts)


def euler_genus(verts: np.ndarray, faces: np.ndarray) -> int:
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


def signed_volumes6(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) six times the signed volume of the tetrahedron each triangle spans with the origin:
    summed over a closed shell, six times the volume it encloses."""
    tri = vertices[faces]
    return np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2]))


def shell_volumes(vertices: np.ndarray, faces: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Signed volume (m^3) of each shell of :func:`shell_labels`: negative for a cavity (a
    shell facing inwards)."""
    return np.bincount(labels, weights=signed_volumes6(vertices, faces)) / 6.0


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
