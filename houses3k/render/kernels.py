"""Numba kernels of the renderer: ray generation, box culling, ground hits, shading and pooling.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

_NO_TEXTURE = np.zeros((1, 1, 3), dtype=np.uint8)


_NO_GROUND_LUT = (np.zeros((1, 1, 3), dtype=np.uint8), np.zeros((1, 1), dtype=np.uint8))


_NO_GRASS = np.zeros((1, 1, 3), dtype=np.float32)


_NO_UV = np.zeros((1, 3, 2), dtype=np.float32)


# texel byte -> float32 byte / 255, exactly as dividing gives it; a lookup is 12 divisions
# fewer a pixel
_BYTE_TO_UNIT = np.arange(256, dtype=np.float32) / np.float32(255.0)


@njit(cache=True, nogil=True, inline="always")
def _house_rgb(f, b1, b2, normals, uv, tex, sun, ambient, textured):
    """Colour of a house hit on face ``f`` at barycentrics (``b1``, ``b2``): texture at its UV
    (bilinear), Lambert sun + ambient."""
    b0 = 1.0 - b1 - b2
    lam = normals[f, 0] * sun[0] + normals[f, 1] * sun[1] + normals[f, 2] * sun[2]
    shade = ambient + (1.0 - ambient) * (lam if lam > 0.0 else 0.0)
    if not textured:
        return 0.7 * shade, 0.7 * shade, 0.7 * shade
    H, W = tex.shape[0], tex.shape[1]
    u = b0 * uv[f, 0, 0] + b1 * uv[f, 1, 0] + b2 * uv[f, 2, 0]
    v = b0 * uv[f, 0, 1] + b1 * uv[f, 1, 1] + b2 * uv[f, 2, 1]
    x = min(max(u * W - 0.5, 0.0), W - 1.001)
    y = min(max((1.0 - v) * H - 0.5, 0.0), H - 1.001)
    x0, y0 = int(x), int(y)
    fx, fy = x - x0, y - y0
    # three scalars, not a list: a list is a heap allocation a pixel
    return (_bilinear(tex, y0, x0, 0, fx, fy) * shade, _bilinear(tex, y0, x0, 1, fx, fy) * shade,
            _bilinear(tex, y0, x0, 2, fx, fy) * shade)


@njit(cache=True, nogil=True, inline="always")
def _bilinear(tex, y0, x0, c, fx, fy):
    """Channel ``c`` of ``tex`` (uint8) at (y0 + fy, x0 + fx), in [0, 1]."""
    t00 = _BYTE_TO_UNIT[tex[y0, x0, c]]
    t01 = _BYTE_TO_UNIT[tex[y0, x0 + 1, c]]
    t10 = _BYTE_TO_UNIT[tex[y0 + 1, x0, c]]
    t11 = _BYTE_TO_UNIT[tex[y0 + 1, x0 + 1, c]]
    top = t00 * (1 - fx) + t01 * fx
    bot = t10 * (1 - fx) + t11 * fx
    return top * (1 - fy) + bot * fy


@njit(cache=True, nogil=True, inline="always")
def _ground_cell(rays, t, i, grass_tile, gs):
    """Grass texel (row, column) under ground hit ``i``; ``gs`` a power of two, so the wrap
    (a floor modulo, also of negative cells) is a mask."""
    px = rays[i, 0] + rays[i, 3] * t[i]
    py = rays[i, 1] + rays[i, 4] * t[i]
    return int(math.floor(py / grass_tile * gs)) & (gs - 1), int(math.floor(px / grass_tile * gs)) & (gs - 1)


@njit(cache=True, nogil=True, inline="always")
def _ground_shade(sun, ambient):
    return ambient + (1.0 - ambient) * sun[2]


@njit(cache=True, nogil=True, inline="always")
def _to_uint8(v):
    """A colour in [0, 1] (float64) to uint8, rounded: what pooling a pixel's samples ends with."""
    v = 0.0 if v < 0.0 else (1.0 if v > 1.0 else v)
    return np.uint8(v * 255.0 + 0.5)


@njit(cache=True, nogil=True, inline="always")
def _luma_px(r, g, b):
    """ITU-R 601 luma of one uint8 RGB pixel, rounded."""
    y = np.float32(r) * np.float32(0.299) + np.float32(g) * np.float32(0.587) + np.float32(b) * np.float32(0.114)
    return np.uint8(y + np.float32(0.5))


@njit(cache=True, nogil=True)
def _shade_kernel(gid, prim, bary, t, rays, house_id, ground_id, normals, uv, tex, grass, sun, ambient,
                  grass_tile, sky, rgb, nrm, want_normals):
    """Per pixel (float RGB, for pooling supersamples): texture at the hit's barycentric UV
    (bilinear), Lambert sun + ambient; grass on the ground; sky elsewhere."""
    textured = tex.shape[0] > 1
    gs = grass.shape[0]
    for i in range(gid.shape[0]):
        g = gid[i]
        if g == house_id:
            f = prim[i]
            if want_normals:
                nrm[i, 0], nrm[i, 1], nrm[i, 2] = normals[f, 0], normals[f, 1], normals[f, 2]
            rgb[i, 0], rgb[i, 1], rgb[i, 2] = _house_rgb(f, bary[i, 0], bary[i, 1], normals, uv, tex, sun,
                                                         ambient, textured)
        elif g == ground_id:
            gj, gi = _ground_cell(rays, t, i, grass_tile, gs)
            shade = _ground_shade(sun, ambient)
            for c in range(3):
                rgb[i, c] = grass[gj, gi, c] * shade
            if want_normals:
                nrm[i, 2] = 1.0
        else:
            for c in range(3):
                rgb[i, c] = sky[c]


@njit(cache=True, nogil=True)
def _ground_colours(grass, sun, ambient, rgb, gray):
    """The final uint8 colour and luma of every grass texel, as a one-sample pixel gets them."""
    shade = _ground_shade(sun, ambient)
    for j in range(grass.shape[0]):
        for i in range(grass.shape[1]):
            for c in range(3):
                rgb[j, i, c] = _to_uint8(np.float64(np.float32(grass[j, i, c] * shade)))
            gray[j, i] = _luma_px(rgb[j, i, 0], rgb[j, i, 1], rgb[j, i, 2])


@njit(cache=True, nogil=True)
def _shade_one_sample(gid, prim, bary, t, rays, house_id, ground_id, normals, uv, tex, ground_rgb,
                      ground_gray, grass_tile, sun, ambient, sky, want_rgb, rgb, gray, depth, mask):
    """One sample per pixel: colour straight to uint8 RGB (if ``want_rgb``) and luma, with depth
    (house and ground) and the house mask, in one pass. Equal, bit for bit, to shading floats
    and then pooling them; the ground's colours come from its per-texel table."""
    textured = tex.shape[0] > 1
    gs = ground_rgb.shape[0]
    sky_u8 = (_to_uint8(np.float64(sky[0])), _to_uint8(np.float64(sky[1])), _to_uint8(np.float64(sky[2])))
    sky_y = _luma_px(sky_u8[0], sky_u8[1], sky_u8[2])
    for i in range(gid.shape[0]):
        g = gid[i]
        mask[i] = g == house_id
        if g == house_id:
            r, gr, b = _house_rgb(prim[i], bary[i, 0], bary[i, 1], normals, uv, tex, sun, ambient, textured)
            r8 = _to_uint8(np.float64(np.float32(r)))
            g8 = _to_uint8(np.float64(np.float32(gr)))
            b8 = _to_uint8(np.float64(np.float32(b)))
            gray[i] = _luma_px(r8, g8, b8)
            if want_rgb:
                rgb[i, 0], rgb[i, 1], rgb[i, 2] = r8, g8, b8
            depth[i] = t[i]
        elif g == ground_id:
            gj, gi = _ground_cell(rays, t, i, grass_tile, gs)
            gray[i] = ground_gray[gj, gi]
            if want_rgb:
                rgb[i, 0], rgb[i, 1], rgb[i, 2] = ground_rgb[gj, gi, 0], ground_rgb[gj, gi, 1], ground_rgb[gj, gi, 2]
            depth[i] = t[i]
        else:
            gray[i] = sky_y
            if want_rgb:
                rgb[i, 0], rgb[i, 1], rgb[i, 2] = sky_u8
            depth[i] = np.inf


_MISS = np.uint32(0xFFFFFFFF)   # Embree's invalid id: what open3d reports for a miss


@njit(cache=True, nogil=True)
def _box_windows(poses, fx, fy, cx, cy, s, H, W, box, out):
    """Per pose, the pixel window [r0, r1) x [c0, c1) of an (H, W) image (``s`` sub-pixels a
    side) that holds the projection of ``box``'s corners, a pixel wider on every side; the
    whole image when a corner is not in front of the camera."""
    for i in range(poses.shape[0]):
        m = poses[i]
        u0, u1, v0, v1 = np.inf, -np.inf, np.inf, -np.inf
        behind = False
        for k in range(8):
            px = box[k & 1, 0] - m[0, 3]
            py = box[(k >> 1) & 1, 1] - m[1, 3]
            pz = box[(k >> 2) & 1, 2] - m[2, 3]
            x = m[0, 0] * px + m[1, 0] * py + m[2, 0] * pz
            y = m[0, 1] * px + m[1, 1] * py + m[2, 1] * pz
            z = m[0, 2] * px + m[1, 2] * py + m[2, 2] * pz
            if z <= 1e-6:
                behind = True
                break
            u = s * (fx * x / z + cx) - 0.5
            v = s * (fy * y / z + cy) - 0.5
            u0, u1, v0, v1 = min(u0, u), max(u1, u), min(v0, v), max(v1, v)
        if behind:
            out[i, 0], out[i, 1], out[i, 2], out[i, 3] = 0, H, 0, W
        else:
            out[i, 0] = min(H, max(0, int(math.floor(v0)) - 1))
            out[i, 1] = min(H, max(0, int(math.ceil(v1)) + 2))
            out[i, 2] = min(W, max(0, int(math.floor(u0)) - 1))
            out[i, 3] = min(W, max(0, int(math.ceil(u1)) + 2))


@njit(cache=True, nogil=True)
def _box_hits(rays, box, windows, offset, keep):
    """Flat indices (plus ``offset``) of the (N, H, W, 6) rays (origin, direction; t >= 0)
    within each image's window (``windows`` (N, 4): r0, r1, c0, c1) that meet the
    axis-aligned ``box`` ((2, 3): min and max corners), into ``keep``; returns how many."""
    H, W = rays.shape[1], rays.shape[2]
    m = 0
    for i in range(rays.shape[0]):
        for r in range(windows[i, 0], windows[i, 1]):
            for c in range(windows[i, 2], windows[i, 3]):
                t0, t1 = 0.0, np.inf
                for a in range(3):
                    o = np.float64(rays[i, r, c, a])
                    d = np.float64(rays[i, r, c, 3 + a])
                    if d == 0.0:
                        if o < box[0, a] or o > box[1, a]:
                            t1 = -1.0
                        continue
                    ta = (box[0, a] - o) / d
                    tb = (box[1, a] - o) / d
                    if ta > tb:
                        ta, tb = tb, ta
                    t0 = max(t0, ta)
                    t1 = min(t1, tb)
                if t0 <= t1:
                    keep[m] = offset + (i * H + r) * W + c
                    m += 1
    return m


@njit(cache=True, nogil=True)
def _scatter_hits(keep, t, gid, prim, uv, t_out, gid_out, prim_out, uv_out):
    for j in range(keep.shape[0]):
        i = keep[j]
        t_out[i] = t[j]
        gid_out[i] = gid[j]
        prim_out[i] = prim[j]
        uv_out[i, 0] = uv[j, 0]
        uv_out[i, 1] = uv[j, 1]


@njit(cache=True, nogil=True)
def _ground_hits(rays, t, gid, half_width, ground_id):
    """Rays that miss the house and go down hit the ground square (z = 0, |x|, |y| <=
    ``half_width``): set their t and geometry id in place."""
    for i in range(rays.shape[0]):
        if gid[i] != 0xFFFFFFFF:
            continue
        dz = rays[i, 5]
        if dz >= 0.0:
            continue
        tg = -rays[i, 2] / dz
        if tg <= 0.0:
            continue
        x = rays[i, 0] + tg * rays[i, 3]
        y = rays[i, 1] + tg * rays[i, 4]
        if abs(x) <= half_width and abs(y) <= half_width:
            t[i] = tg
            gid[i] = ground_id


@njit(cache=True, nogil=True)
def _rays_kernel(poses, fx, fy, cx, cy, s, out):
    """Fill ``out`` (N, H, W, 6) with each pose's origin and its pixel directions (camera z = 1)
    rotated to the world; ``s`` sub-pixels per pixel side."""
    H, W = out.shape[1], out.shape[2]
    for i in range(poses.shape[0]):
        m = poses[i]
        for r in range(H):
            dy = ((r + 0.5) / s - cy) / fy
            for c in range(W):
                dx = ((c + 0.5) / s - cx) / fx
                o = out[i, r, c]
                o[0], o[1], o[2] = m[0, 3], m[1, 3], m[2, 3]
                o[3] = m[0, 0] * dx + m[0, 1] * dy + m[0, 2]
                o[4] = m[1, 0] * dx + m[1, 1] * dy + m[1, 2]
                o[5] = m[2, 0] * dx + m[2, 1] * dy + m[2, 2]


@njit(cache=True, nogil=True)
def _luma(rgb, out):
    """ITU-R 601 luma of uint8 RGB (N, H, W, 3), rounded, into uint8 ``out`` (N, H, W)."""
    for i in range(out.shape[0]):
        for r in range(out.shape[1]):
            for c in range(out.shape[2]):
                out[i, r, c] = _luma_px(rgb[i, r, c, 0], rgb[i, r, c, 1], rgb[i, r, c, 2])


@njit(cache=True, nogil=True)
def _pool_to_uint8(rgb, s, out):
    """Average ``s`` x ``s`` blocks of float RGB in [0, 1] into uint8 ``out`` (N, H/s, W/s, 3)."""
    inv = 1.0 / (s * s)
    for i in range(out.shape[0]):
        for r in range(out.shape[1]):
            for c in range(out.shape[2]):
                for k in range(3):
                    acc = 0.0
                    for a in range(s):
                        for b in range(s):
                            acc += rgb[i, r * s + a, c * s + b, k]
                    out[i, r, c, k] = _to_uint8(acc * inv)


def _pool(img: np.ndarray, s: int) -> np.ndarray:
    n, h, w = img.shape[:3]
    return img.reshape(n, h // s, s, w // s, s, -1).mean(axis=(2, 4))
