"""UV atlas: every planar face of every part gets its own chart, mapped by planar projection at a
fixed texel density and packed into one texture atlas per house.

A chart is the set of triangles that share a part and a plane (normal and offset, quantised to
1e-3). Charts never share texels, so no region of texture repeats anywhere on the house, and
patterns are painted in each chart's own metric coordinates (bricks keep their real size).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

PAD_TEXELS = 1   # bleed around each chart so bilinear filtering never reads a neighbour

# Texel density of a chart against the atlas's: faces that look down are seen only from below
# the eaves and in shade (soffits, slab and balcony undersides) and get half; the faces the
# house stands on are never seen and get an eighth, enough to carry their colour.
UNDERSIDE_DENSITY = 0.5
BASE_DENSITY = 0.125


@dataclass(eq=False)
class Atlas:
    """Chart layout of one geometry.

    Per chart (C,): ``x0``, ``y0`` top-left texel of the padded chart, ``w``, ``h`` its padded
    size in texels, ``umin``, ``vmin`` the chart's origin in its plane (m), ``material`` and
    ``part``; ``basis`` (C, 2, 3) the in-plane unit axes (u horizontal, v up the face).
    ``rotated`` (C,) bool: the chart lies in the atlas turned a quarter (its u runs down the
    atlas rows), so tall charts pack as wide ones; ``density`` (C,) the chart's texels per metre;
    ``face_chart`` (F,) the chart of each triangle;
    ``uv`` (F, 3, 2) texture coordinates in [0, 1] (v up, as OBJ and USD expect); ``width`` x ``height``
    texels; ``texels_per_m``.
    """

    width: int
    height: int
    texels_per_m: float
    x0: np.ndarray
    y0: np.ndarray
    w: np.ndarray
    h: np.ndarray
    umin: np.ndarray
    vmin: np.ndarray
    material: np.ndarray
    part: np.ndarray
    basis: np.ndarray
    rotated: np.ndarray
    density: np.ndarray
    face_chart: np.ndarray
    uv: np.ndarray

    @cached_property
    def texels(self):
        """Every chart texel, charts in material order so each material is one slice.

        Returns ``flat`` (N,) index into the row-major atlas, ``chart`` (N,), ``lu``, ``lv``
        (N,) float32 metric in-plane coordinates of the texel centres (m), and ``bounds``:
        material index -> (start, stop) into those arrays.
        """
        order = np.lexsort((np.arange(len(self.x0)), self.material))
        sizes = (self.w * self.h)[order]
        flat, chart, lu, lv = _chart_texels(order, int(sizes.sum()), self.x0, self.y0, self.w, self.h, self.width,
                                            self.umin, self.vmin, self.density, self.rotated)
        mats = self.material[order]
        ends = np.cumsum(sizes)
        bounds = {}
        for m in np.unique(mats).tolist():
            idx = np.nonzero(mats == m)[0]
            bounds[m] = (int(ends[idx[0]] - sizes[idx[0]]), int(ends[idx[-1]]))
        return flat, chart, lu, lv, bounds


@njit(cache=True)
def _chart_texels(order, n, x0, y0, w, h, width, umin, vmin, density, rotated):
    """The ``n`` texels of charts ``order``, one chart after another, row by row: ``flat`` (n,)
    int64 atlas index, ``chart`` (n,) int64, ``lu``, ``lv`` (n,) float32 texel centres in the
    chart's plane (m), rounded as numpy rounds ``umin.astype(float32) + float32(offset)``."""
    flat = np.empty(n, dtype=np.int64)
    chart = np.empty(n, dtype=np.int64)
    lu = np.empty(n, dtype=np.float32)
    lv = np.empty(n, dtype=np.float32)
    i = 0
    for ch in order:
        cw, tpm = w[ch], density[ch]
        u0, v0 = np.float32(umin[ch]), np.float32(vmin[ch])
        for r in range(h[ch]):
            along_y = np.float32((r + 0.5 - PAD_TEXELS) / tpm)
            for c in range(cw):
                along_x = np.float32((c + 0.5 - PAD_TEXELS) / tpm)
                flat[i] = (y0[ch] + r) * width + x0[ch] + c
                chart[i] = ch
                if rotated[ch]:
                    lu[i] = u0 + along_y
                    lv[i] = v0 + along_x
                else:
                    lu[i] = u0 + along_x
                    lv[i] = v0 + along_y
                i += 1
    return flat, chart, lu, lv


def _plane_basis(normals: np.ndarray) -> np.ndarray:
    """(C, 2, 3) orthonormal in-plane axes: u horizontal where the face is not flat, v = n x u.
    Zero normals (charts of zero-area slivers, which booleans can leave) get +z."""
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    n = np.where(length > 1e-12, normals / np.maximum(length, 1e-300), np.array([0.0, 0.0, 1.0]))
    up = np.abs(n[:, 2]) < 0.9
    u = np.where(
        up[:, None], np.stack([-n[:, 1], n[:, 0], np.zeros(len(n))], axis=1), np.array([1.0, 0.0, 0.0]) - n[:, :1] * n
    )
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(n, u)
    return np.stack([u, v], axis=1)


def shelf_pack(w: np.ndarray, h: np.ndarray) -> tuple[int, int, np.ndarray, np.ndarray]:
    """Pack rectangles of ``w`` x ``h`` texels (K,) on shelves, tallest first (ties by index,
    so the layout is deterministic), in an atlas at least 256 texels wide and a multiple of 64
    wide (of 16 high); returns (width, height, x0 (K,), y0 (K,)), the rectangles' top-left
    corners."""
    n = len(w)
    area = int((w * h).sum())
    width = int(max(256, math.ceil(max(math.sqrt(area * 1.08), float(w.max())) / 64) * 64))
    order = np.lexsort((np.arange(n), -h))
    x0 = np.zeros(n, dtype=np.int64)
    y0 = np.zeros(n, dtype=np.int64)
    cx = cy = row_h = 0
    for c in order.tolist():
        if cx + w[c] > width:
            cy += row_h
            cx = row_h = 0
        x0[c], y0[c] = cx, cy
        cx += int(w[c])
        row_h = max(row_h, int(h[c]))
    height = int(math.ceil((cy + row_h) / 16) * 16)
    return width, height, x0, y0


def _charts(tri: np.ndarray, face_normals: np.ndarray, face_part: np.ndarray):
    """The planar charts of a mesh (triangles (F, 3, 3) m): faces of one part on one plane
    share a chart. Returns (first face of each chart (C,), face -> chart (F,), chart normal
    (C, 3), area-weighted)."""
    offset = np.einsum("ij,ij->i", face_normals, tri[:, 0])
    key = np.column_stack(
        [face_part, np.round(face_normals * 1000).astype(np.int64), np.round(offset * 1000).astype(np.int64)]
    )
    _, first, face_chart = np.unique(key, axis=0, return_index=True, return_inverse=True)
    face_chart = face_chart.reshape(-1)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    cn = np.zeros((len(first), 3))
    np.add.at(cn, face_chart, cross)
    weak = np.linalg.norm(cn, axis=1) < 1e-12  # only slivers: fall back to the quantised key normal
    cn[weak] = key[first[weak], 1:4].astype(np.float64)
    return first, face_chart, cn


def _chart_extents(tri, face_chart, basis, n_charts):
    """Each face's corners in its chart's plane (pu, pv: (F, 3) m) and each chart's bounds
    (umin, vmin, umax, vmax: (C,) m)."""
    pu = np.einsum("fkj,fj->fk", tri, basis[face_chart, 0])
    pv = np.einsum("fkj,fj->fk", tri, basis[face_chart, 1])
    umin = np.full(n_charts, np.inf)
    vmin = np.full(n_charts, np.inf)
    umax = np.full(n_charts, -np.inf)
    vmax = np.full(n_charts, -np.inf)
    np.minimum.at(umin, face_chart, pu.min(1))
    np.minimum.at(vmin, face_chart, pv.min(1))
    np.maximum.at(umax, face_chart, pu.max(1))
    np.maximum.at(vmax, face_chart, pv.max(1))
    return pu, pv, umin, vmin, umax, vmax


def build_atlas(
    vertices: np.ndarray,
    faces: np.ndarray,
    face_normals: np.ndarray,
    face_material: np.ndarray,
    face_part: np.ndarray,
    texels_per_m: float,
) -> Atlas:
    """Lay out the charts of a mesh (vertices (V, 3) m, faces (F, 3)) at ``texels_per_m``:
    the charts, their texel sizes (undersides and the base coarser), the shelf packing, the UVs."""
    tri = vertices[faces]
    first, face_chart, cn = _charts(tri, face_normals, face_part)
    n_charts = len(first)
    basis = _plane_basis(cn)
    pu, pv, umin, vmin, umax, vmax = _chart_extents(tri, face_chart, basis, n_charts)
    unit_n = cn / np.maximum(np.linalg.norm(cn, axis=1, keepdims=True), 1e-300)
    chart_top = np.full(n_charts, -np.inf)
    np.maximum.at(chart_top, face_chart, tri[:, :, 2].max(1))
    down = unit_n[:, 2] < -0.9
    base = down & (chart_top <= vertices[:, 2].min() + 1e-3)
    density = texels_per_m * np.where(base, BASE_DENSITY, np.where(down, UNDERSIDE_DENSITY, 1.0))
    cu = np.ceil((umax - umin) * density).astype(np.int64) + 2 * PAD_TEXELS
    cv = np.ceil((vmax - vmin) * density).astype(np.int64) + 2 * PAD_TEXELS
    rotated = cv > cu
    w = np.where(rotated, cv, cu)
    h = np.where(rotated, cu, cv)
    width, height, x0, y0 = shelf_pack(w, h)

    fc = face_chart
    du = (pu - umin[fc, None]) * density[fc, None]
    dv = (pv - vmin[fc, None]) * density[fc, None]
    rot = rotated[fc, None]
    tu = (x0[fc, None] + PAD_TEXELS + np.where(rot, dv, du)) / width
    tv = 1.0 - (y0[fc, None] + PAD_TEXELS + np.where(rot, du, dv)) / height
    uv = np.stack([tu, tv], axis=2)
    return Atlas(
        width=width,
        height=height,
        texels_per_m=float(texels_per_m),
        x0=x0,
        y0=y0,
        w=w,
        h=h,
        umin=umin,
        vmin=vmin,
        material=face_material[first],
        part=face_part[first],
        basis=basis,
        rotated=rotated,
        density=density,
        face_chart=face_chart,
        uv=uv,
    )
