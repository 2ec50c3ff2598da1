"""Z-buffer rasterisation of a triangle mesh for pinhole views: the first hit of every pixel
centre's ray, as the ray caster reports it (primitive id, barycentrics, planar depth), found by
projecting the triangles instead of tracing the rays.

For the Scan-RL environment's small views this is several times cheaper than Embree: a house
is a few thousand triangles, most under a pixel, while a 160x120 view is 19,200 rays. It needs
every vertex in front of the camera (the env's camera never comes within 25 units of a house);
:func:`rasterize` says when that does not hold, and the caller then casts rays instead.

Conventions are the renderer's (:mod:`houses3k.render`): camera-to-world poses in OpenCV axes
(x right, y down, z forward), pixel centres at (c + 0.5, r + 0.5) / supersample, depth the
camera-z distance, barycentrics (b1, b2) the weights of a face's second and third vertex.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

NEAR = 1e-3   # a vertex closer than this to the camera plane (scene units) cannot be projected safely


def rasterize(vertices: np.ndarray, faces: np.ndarray, pose: np.ndarray, fx: float, fy: float, cx: float,
              cy: float, supersample: int, t: np.ndarray, prim: np.ndarray, bary: np.ndarray,
              cull_back: bool = False) -> bool:
    """Fill ``t`` (H, W) float32 (``inf`` where nothing is hit), ``prim`` (H, W) uint32 (face
    index, 0xFFFFFFFF on a miss) and ``bary`` (H, W, 2) float32 with the first hits of one view
    (``pose`` (4, 4)) of the mesh ``vertices`` (V, 3) float32 / ``faces`` (F, 3). Returns False,
    writing nothing useful, when a vertex is not in front of the camera.

    ``cull_back`` skips faces turned away from the camera, which is exact for a closed,
    outward-oriented mesh (:func:`closed_outward`): with every vertex in front of it, the camera
    is outside the mesh, so a ray's first hit is where it enters, on a face turned towards it.
    """
    return bool(_rasterize(vertices, faces, pose, float(fx), float(fy), float(cx), float(cy),
                           int(supersample), t, prim, bary, bool(cull_back)))


def closed_outward(vertices: np.ndarray, faces: np.ndarray) -> bool:
    """Whether (V, 3) ``vertices`` / (F, 3) ``faces`` are a closed, consistently oriented
    surface with outward normals: every directed edge appears once and its reverse once, and
    the signed volume is positive."""
    f = np.asarray(faces, dtype=np.int64)
    if len(f) == 0:
        return False
    nv = len(vertices)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    fwd, rev = np.sort(e[:, 0] * nv + e[:, 1]), np.sort(e[:, 1] * nv + e[:, 0])
    if (np.diff(fwd) == 0).any() or not np.array_equal(fwd, rev):
        return False
    v = np.asarray(vertices, dtype=np.float64)
    return float(np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum()) > 0


@njit(cache=True, nogil=True)
def _rasterize(vertices, faces, pose, fx, fy, cx, cy, s, t, prim, bary, cull_back):
    H, W = t.shape
    nv = vertices.shape[0]
    # camera-frame depth and sub-pixel coordinates of every vertex: the ray of sub-pixel
    # (r, c) has direction (((c + 0.5) / s - cx) / fx, ((r + 0.5) / s - cy) / fy, 1)
    px = np.empty(nv)
    py = np.empty(nv)
    pz = np.empty(nv)
    for i in range(nv):
        dx = vertices[i, 0] - pose[0, 3]
        dy = vertices[i, 1] - pose[1, 3]
        dz = vertices[i, 2] - pose[2, 3]
        x = pose[0, 0] * dx + pose[1, 0] * dy + pose[2, 0] * dz
        y = pose[0, 1] * dx + pose[1, 1] * dy + pose[2, 1] * dz
        z = pose[0, 2] * dx + pose[1, 2] * dy + pose[2, 2] * dz
        if z < NEAR:
            return False
        px[i] = s * (fx * x / z + cx) - 0.5   # in sub-pixel index units: centre c sits at c
        py[i] = s * (fy * y / z + cy) - 0.5
        pz[i] = z
    for r in range(H):
        for c in range(W):
            t[r, c] = np.inf
            prim[r, c] = 0xFFFFFFFF
            bary[r, c, 0] = 0.0
            bary[r, c, 1] = 0.0
    for f in range(faces.shape[0]):
        a, b, e = faces[f, 0], faces[f, 1], faces[f, 2]
        ax, ay, bx, by, ex, ey = px[a], py[a], px[b], py[b], px[e], py[e]
        area = (bx - ax) * (ey - ay) - (by - ay) * (ex - ax)
        # x right and y down: a face turned towards the camera winds clockwise here
        if area == 0.0 or (cull_back and area > 0.0):
            continue
        c0 = max(0, int(math.ceil(min(ax, bx, ex))))
        c1 = min(W - 1, int(math.floor(max(ax, bx, ex))))
        r0 = max(0, int(math.ceil(min(ay, by, ey))))
        r1 = min(H - 1, int(math.floor(max(ay, by, ey))))
        if c0 > c1 or r0 > r1:
            continue   # covers no pixel centre
        inv_area = 1.0 / area
        iza, izb, ize = 1.0 / pz[a], 1.0 / pz[b], 1.0 / pz[e]
        for r in range(r0, r1 + 1):
            for c in range(c0, c1 + 1):
                # screen-space weights of the three vertices; a centre on an edge counts for
                # both faces that share it (up to rounding), so a closed mesh shows no cracks
                wa = ((ex - bx) * (r - by) - (ey - by) * (c - bx)) * inv_area
                wb = ((ax - ex) * (r - ey) - (ay - ey) * (c - ex)) * inv_area
                we = ((bx - ax) * (r - ay) - (by - ay) * (c - ax)) * inv_area
                if wa < 0.0 or wb < 0.0 or we < 0.0:
                    continue
                iz = wa * iza + wb * izb + we * ize   # 1/depth is linear in screen space
                z = 1.0 / iz
                if z < t[r, c]:
                    t[r, c] = z
                    prim[r, c] = f
                    bary[r, c, 0] = wb * izb * z     # perspective-correct weights
                    bary[r, c, 1] = we * ize * z
    return True
