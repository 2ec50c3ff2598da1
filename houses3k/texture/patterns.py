"""Material patterns drawn in chart-local metres, one numba kernel per pattern: brick, siding,
render, stone, board-and-batten, shingle, timber, panels, clay tile, roof shingle, slate, standing-
seam metal, membrane, gravel, painted wood, wood, concrete, planks and glass.

Every kernel has the signature ``kernel(lu, lv, cs, tix, pal, acc, prm, out)`` and paints its
material's own colour into ``out`` (3, N) float64; :func:`finish` then adds the wear every
material shares and clips it into (3, N) float32 in [0, 1]. :func:`paint_material` runs both.
Each draws the elements its material is made of (courses, boards, seams, sheets, fixings) at
their real size, with the wear real ones carry (joints, grain, knots, screw heads, laps,
patches, grime), so that the dark and flat materials too give structure-from-motion corners
to hold on to. :data:`PATTERNS` maps a paint's ``pattern`` name to its kernel.

The building blocks come first (integer hashes, value noise in metres, box-filtered lines, and
the finish every material gets), in this module with the kernels: numba's on-disk cache is
invalidated only by an edit to the file a kernel is defined in, and the kernels inline them.
The finish is a pass of its own over a material's texels, written without branches: LLVM then
runs it four texels at a time, where the kernels' branching loops run one.
A kernel gets, per texel, ``lu``, ``lv`` (m, float32) its coordinates in its chart's plane
(``lv`` up the face, so on a wall the height above the chart's plane origin), ``cs`` a per-chart
seed (int64) and ``tix`` its flat index in the atlas (int64); per material, ``pal`` (K, 3) float32
palette, ``acc`` (3,) accent colour, and ``prm`` (float64, indexed by :data:`SCALE` ...
:data:`SEED`).
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

SCALE, DETAIL, CONTRAST, TEXEL_M, WALL, SEED = range(6)
N_PARAMS = 6


@intrinsic
def _hash01(typingctx, a, b, c):
    """:func:`h01` (int64 arguments, float64 result). Every step of the hash is modulo 2**32
    and its result fits 24 bits, so it is emitted on 32-bit integers: numba would widen them to
    64 bits, whose multiplies and conversions to float vector units lack."""
    sig = types.float64(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        i32 = ir.IntType(32)

        def k(v):
            return ir.Constant(i32, v)

        a32, b32, c32 = (builder.trunc(x, i32) for x in args)
        h = builder.add(builder.mul(a32, k(0x9E3779B1)), builder.mul(b32, k(0x85EBCA77)))
        h = builder.add(builder.add(h, builder.mul(c32, k(0xC2B2AE3D))), k(0x27D4EB2F))
        h = builder.xor(h, builder.lshr(h, k(16)))
        h = builder.mul(h, k(0x7FEB352D))
        h = builder.xor(h, builder.lshr(h, k(15)))
        h = builder.mul(h, k(0x846CA68B))
        h = builder.xor(h, builder.lshr(h, k(16)))
        top = builder.sitofp(builder.lshr(h, k(8)), ir.DoubleType())
        return builder.fmul(top, ir.Constant(ir.DoubleType(), 1.0 / 16777216.0))

    return sig, codegen


@intrinsic
def _floor_int(typingctx, x):
    """``int(math.floor(x))`` of a float64 of magnitude under 2**31, converted through 32 bits,
    which vector units can (they have no 64-bit conversion): int64."""
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        floor = builder.module.declare_intrinsic("llvm.floor", [ir.DoubleType()])
        whole = builder.call(floor, [args[0]])
        return builder.sext(builder.fptosi(whole, ir.IntType(32)), ir.IntType(64))

    return sig, codegen


@njit(cache=True, inline="always", error_model="numpy")
def h01(a, b, c):
    """Hash of three integers to a float in [0, 1): one avalanche round over a weighted sum
    (the kernels call it tens of times a texel)."""
    return _hash01(a, b, c)


@njit(cache=True, inline="always", error_model="numpy")
def ifloor(x):
    """``int(math.floor(x))`` for ``x`` of magnitude under 2**31 (the lattice cells of a house)."""
    return _floor_int(float(x))


@njit(cache=True, inline="always", error_model="numpy")
def vnoise(x, y, s):
    """Smooth value noise in [-1, 1] with features of about 1 unit of ``x`` and ``y``."""
    fx0 = math.floor(x)
    fy0 = math.floor(y)
    i = ifloor(x)
    j = ifloor(y)
    fx = x - fx0
    fy = y - fy0
    ux = fx * fx * (3.0 - 2.0 * fx)
    uy = fy * fy * (3.0 - 2.0 * fy)
    a = h01(i, j, s)
    b = h01(i + 1, j, s)
    c = h01(i, j + 1, s)
    d = h01(i + 1, j + 1, s)
    lo = a + (b - a) * ux
    hi = c + (d - c) * ux
    return 2.0 * (lo + (hi - lo) * uy) - 1.0


@njit(cache=True, inline="always", error_model="numpy")
def cover(x, period, width, ts):
    """Share of a texel of size ``ts`` (m) centred at ``x`` covered by lines ``width`` wide that
    start every ``period``: box-filtered joints, so thin mortar does not alias."""
    z = x - width * 0.5
    f = z - period * math.floor(z / period)
    d = min(f, period - f)
    return min(max((ts + width) * 0.5 - d, 0.0), min(ts, width)) / ts


@njit(cache=True, inline="always", error_model="numpy")
def clip01(x):
    return min(max(x, 0.0), 1.0)


@njit(cache=True, inline="always", error_model="numpy")
def pick(pal, h1, h2, amp):
    """A palette colour chosen by ``h1``, its brightness jittered by ``amp`` * (``h2`` - 0.5)."""
    n = pal.shape[0]
    k = min(int(h1 * n), n - 1)
    j = 1.0 + amp * (h2 - 0.5)
    return pal[k, 0] * j, pal[k, 1] * j, pal[k, 2] * j


@njit(cache=True, inline="always", error_model="numpy")
def two_colours(pal):
    """The first two palette colours (the first twice for a one-colour palette), as six floats.
    Kernels read their palette and accent before the texel loop: a read of ``pal`` inside it
    could alias ``out`` for all LLVM knows, and keeps the loop from vectorising."""
    n = pal.shape[0]
    return pal[0, 0], pal[0, 1], pal[0, 2], pal[1 % n, 0], pal[1 % n, 1], pal[1 % n, 2]


@njit(cache=True, inline="always", error_model="numpy")
def lerp(r, g, b, r2, g2, b2, t):
    t = clip01(t)
    return r + (r2 - r) * t, g + (g2 - g) * t, b + (b2 - b) * t


@njit(cache=True, inline="always", error_model="numpy")
def amp_of(prm):
    """Element-to-element brightness jitter: ``detail`` scales it, each step of ``contrast``
    (the QC's redesign) widens it, as weathered material of one kind varies more."""
    return prm[DETAIL] * 0.22 * (1.0 + 0.8 * prm[CONTRAST])


@njit(cache=True, inline="always", error_model="numpy")
def put(out, i, r, g, b):
    """A kernel's colour of texel ``i`` into ``out`` (3, N) float64, for :func:`finish`."""
    out[0, i] = r
    out[1, i] = g
    out[2, i] = b


@njit(cache=True, error_model="numpy")
def finish(lu, lv, cs, tix, prm, base, out):
    """Variation shared by every material, over the colours ``base`` (3, N) float64 a kernel
    painted, clipped into ``out`` (3, N) float32: texel grain, mottling at 0.3 m and 1.3 m,
    stains of about 5 m; the dirt real surfaces collect (spots of a few centimetres, stains of a
    few decimetres, lighter than a dark material and darker than a light one); on walls, streaks
    running down the face. With ``contrast`` the dirt is heavier and the darkest tones are lifted
    off black, so the material's own detail shows.

    Every choice is a select, not a branch (the streak and a cell's spot are worked out for every
    texel and kept where they apply), so that the loop vectorises; each value is the one the
    branching form gives, bit for bit."""
    detail = prm[DETAIL]
    contrast = prm[CONTRAST]
    seed = int(prm[SEED])
    wall = prm[WALL] > 0.0
    streaky = 0.12 * detail * (1.0 + 0.5 * contrast)
    heavy = detail * (1.0 + 0.6 * contrast)
    lifted = contrast > 0.0
    lift = min(0.3, 0.12 * contrast)
    r_in, g_in, b_in = base[0], base[1], base[2]
    r_out, g_out, b_out = out[0], out[1], out[2]
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        fine = 2.0 * h01(tix[i], seed, 11) - 1.0
        mid = vnoise(x * 3.1, y * 3.1, c * 8 + 1)
        coarse = vnoise(x * 0.77, y * 0.77, c * 8 + 2)
        large = vnoise(x * 0.2, y * 0.2, c * 8 + 3)
        grain = vnoise(x * 25.0, y * 25.0, c * 8 + 7) + 0.7 * vnoise(x * 10.0, y * 10.0, c * 8 + 8)
        k = 1.0 + detail * (0.05 * fine + 0.06 * grain + 0.06 * mid + 0.08 * coarse)
        k -= clip01(large * 1.6 - 0.45) * 0.25 * detail
        streak = vnoise(x * 4.2, y * 0.35, c * 8 + 4)
        streaked = k * (1.0 - streaky * max(streak, 0.0))
        k = streaked if wall else k
        r = r_in[i] * k
        g = g_in[i] * k
        b = b_in[i] * k
        lum = 0.3 * r + 0.59 * g + 0.11 * b
        dusty = lum < 0.3   # dust shows on dark surfaces, grime on light ones
        stain = vnoise(x * 2.8, y * 2.8, c * 8 + 5) + 0.4 * vnoise(x * 8.0, y * 8.0, c * 8 + 6)
        t = 0.1 * heavy * clip01((stain - 0.45) * 6.0)
        # spots: one in half of the 0.3 m cells, 3-9 cm across
        ci, cj = ifloor(x / 0.3), ifloor(y / 0.3)
        rad = 0.03 + 0.06 * h01(ci, cj, c + 52)
        dx = x - (ci + 0.2 + 0.6 * h01(ci, cj, c + 53)) * 0.3
        dy = y - (cj + 0.2 + 0.6 * h01(ci, cj, c + 54)) * 0.3
        spotted = t + 0.22 * heavy * clip01((rad - math.sqrt(dx * dx + dy * dy)) / 0.01)
        t = spotted if h01(ci, cj, c + 51) < 0.5 else t
        r, g, b = lerp(r, g, b, 0.62 if dusty else 0.22, 0.6 if dusty else 0.2, 0.56 if dusty else 0.17, t)
        r = lift + r * (1.0 - lift) if lifted else r
        g = lift + g * (1.0 - lift) if lifted else g
        b = lift + b * (1.0 - lift) if lifted else b
        r_out[i] = clip01(r)
        g_out[i] = clip01(g)
        b_out[i] = clip01(b)


@njit(cache=True, error_model="numpy")
def brick(lu, lv, cs, tix, pal, acc, prm, out):
    bl = prm[SCALE]
    bh = bl * 0.325
    ts = prm[TEXEL_M]
    amp = amp_of(prm)
    dark = 0.9 + 0.2 * (prm[DETAIL] > 0.0)
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        row = ifloor(y / bh)
        uu = x + (row % 2) * 0.5 * bl
        col = ifloor(uu / bl)
        r, g, b = pick(pal, h01(col, row, c), h01(col, row, c + 7), amp)
        if h01(col, row, c + 13) > 0.93:   # an over-fired brick
            r, g, b = r * 0.72, g * 0.72, b * 0.72
        fv = (y - row * bh) / bh
        k = 1.0 - 0.12 * prm[DETAIL] * clip01((fv - 0.78) / 0.22)   # shadow under the bed joint above
        r, g, b = r * k, g * k, b * k
        joint = max(cover(uu, bl, 0.011, ts), cover(y, bh, 0.011, ts))
        r, g, b = lerp(r, g, b, acc[0] * dark, acc[1] * dark, acc[2] * dark, joint)
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def siding(lu, lv, cs, tix, pal, acc, prm, out):
    bh = prm[SCALE]
    ts = prm[TEXEL_M]
    amp = amp_of(prm)
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        row = ifloor(y / bh)
        fv = (y - row * bh) / bh
        seg_len = 2.4 + 2.0 * h01(row, c, 1)
        uu = x + 3.0 * h01(row, c, 2)
        seg = ifloor(uu / seg_len)
        r, g, b = pick(pal, h01(seg, row, c), h01(seg, row, c + 7), amp)
        k = 1.0 - 0.45 * clip01(1.0 - fv / 0.14) + 0.06 * clip01((fv - 0.8) / 0.2)
        r, g, b = lerp(r * k, g * k, b * k, acc[0], acc[1], acc[2], cover(uu, seg_len, 0.012, ts))
        put(out, i, r, g, b)


@njit(cache=True, inline="always", error_model="numpy")
def _patch(x, y, c, cell, share, lo, hi):
    """Where (x, y) lies in one of the rectangular patches laid in ``share`` of the ``cell``-metre
    cells (each ``lo``-``hi`` m a side): the patch's hash in [0, 1) and its distance to its own
    edge (m); else (-1, 0). Selects, not branches, so a kernel's loop may vectorise."""
    pu, pv = ifloor(x / cell), ifloor(y / cell)
    w = lo + (hi - lo) * h01(pu, pv, c + 22)
    h = lo + (hi - lo) * h01(pu, pv, c + 23)
    dx = x - (pu * cell + (cell - w) * h01(pu, pv, c + 24))
    dy = y - (pv * cell + (cell - h) * h01(pu, pv, c + 25))
    inside = (h01(pu, pv, c + 21) < share) & (dx > 0.0) & (dy > 0.0) & (dx < w) & (dy < h)
    edge = min(min(dx, w - dx), min(dy, h - dy))
    return (h01(pu, pv, c + 26) if inside else -1.0), (edge if inside else 0.0)


@njit(cache=True, error_model="numpy")
def stucco(lu, lv, cs, tix, pal, acc, prm, out):
    """Render: trowelled mottling, damp blotches, patched repairs, aggregate, control joints every
    few metres and splash-zone grime above the ground."""
    ts = prm[TEXEL_M]
    detail = prm[DETAIL]
    wear = detail * (1.0 + prm[CONTRAST])
    damp_k = (0.09 + 0.05 * prm[CONTRAST]) * detail
    n = pal.shape[0]
    r0, g0, b0, r1, g1, b1 = two_colours(pal)
    r2, g2, b2 = pal[2 % n, 0], pal[2 % n, 1], pal[2 % n, 2]
    ar, ag, ab = acc[0], acc[1], acc[2]
    # the trowel arcs' radii in a loop of their own: math.hypot would keep the main loop from
    # vectorising. The arc's centre is x - floor(2x) / 4, a quarter-metre step per half-metre
    # cell (not x mod 0.5, which would subtract floor(2x) / 2): the released textures are drawn
    # with it, so it stays as written
    radius = np.empty(lu.shape[0])
    for i in range(lu.shape[0]):
        x = lu[i]
        radius[i] = math.hypot(x - 0.5 * ifloor(x / 0.5) * 0.5, lv[i])
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        mid = vnoise(x * 3.1, y * 3.1, c * 8 + 1)
        coarse = vnoise(x * 0.77, y * 0.77, c * 8 + 2)
        r, g, b = lerp(r0, g0, b0, r1, g1, b1, 0.5 + 0.6 * coarse)
        r, g, b = lerp(r, g, b, r2, g2, b2, 0.5 + 0.5 * mid)
        arc = math.sin(7.0 * radius[i] + 5.0 * mid)
        k = 1.0 + 0.02 * wear * arc   # trowel arcs, faint
        k += 0.08 * detail * (h01(ifloor(x / 0.025), ifloor(y / 0.025), c + 5) - 0.5)   # aggregate
        # damp blotches: where the render stays wet, with the sharp tide marks they dry to
        damp = vnoise(x * 3.5, y * 2.5, c + 6) + 0.5 * vnoise(x * 9.0, y * 7.0, c + 7)
        k -= damp_k * clip01((damp - 0.35) * 8.0)
        ph, pd = _patch(x, y, c, 1.8, 0.3, 0.3, 1.0)
        patched = k * ((0.93 if ph < 0.5 else 1.06) if pd > 0.01 else 0.9)   # a repair, a shade off
        k = patched if ph >= 0.0 else k
        k -= 0.16 * wear * clip01(1.0 - y / 0.45)   # splash zone
        r, g, b = r * k, g * k, b * k
        period = 3.0 + 1.5 * h01(c, 0, 3)
        r, g, b = lerp(r, g, b, ar, ag, ab, 0.7 * cover(x, period, 0.012, ts))
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def stone(lu, lv, cs, tix, pal, acc, prm, out):
    s = prm[SCALE]
    rh = s * 0.7
    amp = amp_of(prm)
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        row = ifloor(y / rh)
        length = s * (0.8 + 0.9 * h01(row, c, row * 3))
        uu = x + s * 2.0 * h01(row, c, 0)
        col = ifloor(uu / length)
        fu = uu - col * length
        fv = y - row * rh
        d = min(min(fu, length - fu), min(fv, rh - fv))
        wobble = 0.012 * (1.0 + vnoise(x * 20.0, y * 20.0, c + 9))
        if d < 0.018 + wobble:
            r, g, b = acc[0], acc[1], acc[2]
        else:
            r, g, b = pick(pal, h01(col, row, c), h01(col, row, c + 7), amp)
            k = 1.0 - 5.0 * max(0.05 - d, 0.0)
            r, g, b = r * k, g * k, b * k
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def board_batten(lu, lv, cs, tix, pal, acc, prm, out):
    bw = prm[SCALE]
    ts = prm[TEXEL_M]
    amp = amp_of(prm)
    detail = prm[DETAIL]
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        col = ifloor(x / bw)
        grain = 1.0 + 0.07 * detail * math.sin(x * 140.0 + 10.0 * vnoise(x * 3.1, y * 3.1, c + 1)
                                                + 3.0 * vnoise(x * 20.0, y * 2.0, c + 2))
        r, g, b = pick(pal, h01(col, 0, c), h01(col, 0, c + 7), amp)
        k = grain * (1.0 + 0.12 * cover(x, bw, 0.055, ts))
        r, g, b = lerp(r * k, g * k, b * k, acc[0], acc[1], acc[2], cover(x - 0.055, bw, 0.025, ts))
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def shingle(lu, lv, cs, tix, pal, acc, prm, out):
    s = prm[SCALE]
    rh = s * 0.6
    ts = prm[TEXEL_M]
    amp = amp_of(prm)
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        row = ifloor(y / rh)
        fv = (y - row * rh) / rh
        width = s * (0.6 + 0.9 * h01(row, c, row + 11))
        uu = x + width * h01(row, c, 0)
        col = ifloor(uu / width)
        r, g, b = pick(pal, h01(col, row, c), h01(col, row, c + 7), amp)
        k = 1.0 - 0.35 * clip01(1.0 - fv / 0.18)
        r, g, b = lerp(r * k, g * k, b * k, acc[0], acc[1], acc[2], cover(uu, width, 0.012, ts))
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def timber(lu, lv, cs, tix, pal, acc, prm, out):
    """Horizontal boards: grain, staggered butt joints, knots and nail pairs at the studs."""
    bh = prm[SCALE]
    ts = prm[TEXEL_M]
    amp = amp_of(prm)
    detail = prm[DETAIL]
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        row = ifloor(y / bh)
        fv = y - row * bh
        seg_len = 1.8 + 1.5 * h01(row, c, row)
        uu = x + 2.0 * h01(row, c, 0)
        seg = ifloor(uu / seg_len)
        fu = uu - seg * seg_len
        grain = 1.0 + 0.09 * detail * math.sin(y * 180.0 + 14.0 * vnoise(x * 3.1, y * 3.1, c + 1)
                                                + 2.0 * vnoise(x * 2.0, y * 20.0, c + 2))
        r, g, b = pick(pal, h01(seg, row, c), h01(seg, row, c + 7), amp)
        r, g, b = r * grain, g * grain, b * grain
        kx = seg_len * (0.15 + 0.7 * h01(seg, row, c + 17))   # one knot on most boards
        ky = bh * (0.3 + 0.4 * h01(seg, row, c + 19))
        kr = 0.012 + 0.018 * h01(seg, row, c + 23)
        dk = ((fu - kx) * 0.5) ** 2 + (fv - ky) ** 2
        if h01(seg, row, c + 29) < 0.6 and dk < kr * kr:
            r, g, b = lerp(r, g, b, acc[0], acc[1], acc[2], 0.55 * detail)
        nail_x = x + 0.6 * h01(c, 1, 31)
        nx = nail_x - 0.6 * math.floor(nail_x / 0.6)
        if min(nx, 0.6 - nx) < 0.009 and abs(fv - 0.75 * bh) < 0.009:
            r, g, b = lerp(r, g, b, acc[0], acc[1], acc[2], 0.8)
        joint = max(cover(y, bh, 0.01, ts), cover(uu, seg_len, 0.008, ts))
        r, g, b = lerp(r, g, b, acc[0], acc[1], acc[2], joint)
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def panel(lu, lv, cs, tix, pal, acc, prm, out):
    """Cladding panels: open joints, a sheen across each panel, exposed screw heads along the
    edges, and stains running down from some of the top screws."""
    pw = prm[SCALE]
    ph = pw * 2.5
    ts = prm[TEXEL_M]
    amp = amp_of(prm)
    wear = prm[DETAIL] * (1.0 + prm[CONTRAST])
    screw = 0.015   # a screw head with its washer
    inset = 0.06
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        col = ifloor(x / pw)
        row = ifloor(y / ph)
        fu = x - col * pw
        fv = y - row * ph
        r, g, b = pick(pal, h01(col, row, c), h01(col, row, c + 7), amp)
        k = 1.0 + 0.06 * prm[DETAIL] * (fu / pw - 0.5) * (2.0 * h01(col, row, c + 3) - 1.0)
        # screws: down both vertical edges every ph/6, along top and bottom every pw/4
        sx = min(fu, pw - fu) - inset
        step_v = ph / 6.0
        sv = fv - inset
        qv = sv - step_v * math.floor(sv / step_v + 0.5)
        step_u = pw / 4.0
        su = fu - inset
        qu = su - step_u * math.floor(su / step_u + 0.5)
        sy = min(fv, ph - fv) - inset
        on_screw = (sx * sx + qv * qv < screw * screw and fv > inset * 0.5 and fv < ph - inset * 0.5) or \
                   (sy * sy + qu * qu < screw * screw and fu > inset * 0.5 and fu < pw - inset * 0.5)
        # a stain below a top screw
        top = ph - inset - fv
        if top > 0.0 and top < 0.8 and abs(qu) < 0.012 and h01(col, row * 16 + ifloor(su / step_u + 0.5), c + 5) < 0.4:
            k -= 0.14 * wear * (1.0 - top / 0.8)
        r, g, b = r * k, g * k, b * k
        if on_screw:
            r, g, b = lerp(r, g, b, 0.72, 0.72, 0.70, 0.6)
        joint = max(cover(x, pw, 0.015, ts), cover(y, ph, 0.015, ts))
        r, g, b = lerp(r, g, b, acc[0], acc[1], acc[2], joint)
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def clay_tile(lu, lv, cs, tix, pal, acc, prm, out):
    tw = prm[SCALE]
    th = tw * 0.8
    amp = amp_of(prm)
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        row = ifloor(y / th)
        uu = x + (row % 2) * 0.5 * tw
        col = ifloor(uu / tw)
        fu = (uu - col * tw) / tw
        fv = (y - row * th) / th
        r, g, b = pick(pal, h01(col, row, c), h01(col, row, c + 7), amp)
        k = (0.72 + 0.28 * math.sin(math.pi * fu)) * (1.0 - 0.4 * clip01(1.0 - fv / 0.15))
        r, g, b = r * k, g * k, b * k
        if h01(col, row, c + 13) > 0.9:   # lichen on the odd tile
            r, g, b = lerp(r, g, b, 0.55, 0.58, 0.42, 0.35 * prm[DETAIL])
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def roof_shingle(lu, lv, cs, tix, pal, acc, prm, out):
    tw = prm[SCALE]
    th = tw * 0.43
    ts = prm[TEXEL_M]
    amp = amp_of(prm)
    seed = int(prm[SEED])
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        row = ifloor(y / th)
        uu = x + tw * (0.5 * (row % 2) + 0.25 * h01(row, c, 0))
        col = ifloor(uu / tw)
        fv = (y - row * th) / th
        r, g, b = pick(pal, h01(col, row, c), h01(col, row, c + 7), amp)
        k = (1.0 + 0.25 * prm[DETAIL] * (2.0 * h01(tix[i], seed, 5) - 1.0)) * (1.0 - 0.45 * clip01(1.0 - fv / 0.12))
        r, g, b = r * k, g * k, b * k
        slot = cover(uu, tw, 0.012, ts) * (fv < 0.55)
        r, g, b = lerp(r, g, b, acc[0], acc[1], acc[2], slot)
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def slate(lu, lv, cs, tix, pal, acc, prm, out):
    s = prm[SCALE]
    th = s * 0.5
    ts = prm[TEXEL_M]
    amp = amp_of(prm)
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        row = ifloor(y / th)
        tw = s * 0.6 * (0.8 + 0.4 * h01(row, c, row + 5))
        uu = x + tw * h01(row, c, 0)
        col = ifloor(uu / tw)
        fv = (y - row * th) / th
        r, g, b = pick(pal, h01(col, row, c), h01(col, row, c + 7), amp)
        k = 1.0 - 0.35 * clip01(1.0 - fv / 0.1)
        if h01(col, row, c + 13) > 0.94:   # a replaced slate, not yet weathered
            k *= 1.18
        r, g, b = lerp(r * k, g * k, b * k, acc[0], acc[1], acc[2], cover(uu, tw, 0.01, ts))
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def metal_seam(lu, lv, cs, tix, pal, acc, prm, out):
    """Standing-seam metal: each seam lit on one side and shadowed on the other, oil-canning in
    the pans, staggered end laps, and chalky run-off streaks down the slope."""
    pw = prm[SCALE]
    ts = prm[TEXEL_M]
    amp = amp_of(prm)
    detail = prm[DETAIL]
    wear = detail * (1.0 + prm[CONTRAST])
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        col = ifloor(x / pw)
        fu = x - col * pw
        r, g, b = pick(pal, h01(col, 0, c), h01(col, 0, c + 7), amp)
        k = 1.0 + 0.04 * detail * vnoise(x * 6.0, y * 0.5, c + 9)
        k += 0.05 * detail * math.sin(math.pi * fu / pw) * vnoise(x * 3.0, y * 1.2, c + 10)   # oil-canning
        k += 0.05 * wear * max(vnoise(x * 9.0, y * 0.25, c + 11), 0.0)   # run-off
        lap_len = 3.0 + 3.0 * h01(col, 1, c)
        lap = cover(y + lap_len * h01(col, 2, c), lap_len, 0.015, ts)
        r, g, b = r * k, g * k, b * k
        lit = cover(x, pw, 0.012, ts)
        r, g, b = r * (1.0 + 0.4 * lit), g * (1.0 + 0.4 * lit), b * (1.0 + 0.4 * lit)
        shadow = max(cover(x - 0.02, pw, 0.016, ts), lap)
        r, g, b = lerp(r, g, b, acc[0], acc[1], acc[2], shadow)
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def _walkway(x, y, c):
    """Where a chart has a walkway of pads (a strip every 7 m, on most charts): the pad's
    brightness jitter in [0, 1), or -1 off the pads (gaps between them and missing pads
    included). Pads are 0.55-0.75 m, laid by hand: no two alike."""
    if h01(c, 5, 0) > 0.7:
        return -1.0
    y0 = 1.2 + 4.0 * h01(c, 6, 0)
    strip = ifloor((y - y0) / 7.0)
    sy = y - y0 - 7.0 * strip
    pu = ifloor(x / 0.8)
    size = 0.55 + 0.2 * h01(pu, strip, c + 42)
    off = 0.05 * h01(pu, strip, c + 43)
    fu = x - pu * 0.8 - off
    if fu < 0.0 or fu > size or sy < off or sy > off + size or h01(pu, strip, c + 44) < 0.12:
        return -1.0
    return h01(pu, strip, c + 41)


@njit(cache=True, error_model="numpy")
def membrane(lu, lv, cs, tix, pal, acc, prm, out):
    """A membrane roof laid in 1 m rolls: welded lap seams and staggered end laps, roll-to-roll
    tone, repair patches with their beads, a walkway of pads, and silt where water ponds."""
    amp = amp_of(prm) * 1.4   # sheets from different lots, weathered apart
    detail = prm[DETAIL]
    wear = detail * (1.0 + prm[CONTRAST])
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        iv = ifloor(y)
        fv = y - iv
        length = 6.0 + 4.0 * h01(iv, 1, c)
        uu = x + length * h01(iv, 2, c)
        iu = ifloor(uu / length)
        fu = uu - iu * length
        r, g, b = pick(pal, h01(iu, iv, c), h01(iu, iv, c + 7), amp)
        k = 1.0 + 0.15 * detail * vnoise(x * 0.77, y * 0.77, c + 2) + 0.1 * detail * vnoise(x * 8.0, y * 8.0, c + 3)
        r, g, b = r * k, g * k, b * k
        ph, pd = _patch(x, y, c, 2.0, 0.6, 0.3, 1.0)   # repairs, welded round their edge
        if ph >= 0.0:
            t = 0.75 if ph < 0.5 else 1.3
            r, g, b = r * t, g * t, b * t
            if pd < 0.015:
                r, g, b = lerp(r, g, b, 0.5, 0.5, 0.48, 0.5 * detail)
        if fv < 0.012 or fu < 0.012:   # the weld bead of a lap
            r, g, b = lerp(r, g, b, 0.5, 0.5, 0.48, 0.45 * detail)
        elif fv < 0.04 or fu < 0.04:
            r, g, b = r * 0.82, g * 0.82, b * 0.82
        pad = _walkway(x, y, c)
        if pad >= 0.0:
            t = 0.5 * (1.0 + 0.3 * (pad - 0.5)) * (1.0 + 0.06 * vnoise(x * 15.0, y * 15.0, c + 4))
            r, g, b = t, t, t * 0.97
        pond = vnoise(x * 0.6, y * 0.6, c + 31) + 0.3 * vnoise(x * 4.0, y * 4.0, c + 32)
        if pond > 0.5:   # silt left where water ponds
            r, g, b = lerp(r, g, b, 0.55, 0.53, 0.5, 0.18 * wear * clip01((pond - 0.5) * 8.0))
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def gravel(lu, lv, cs, tix, pal, acc, prm, out):
    """Ballast gravel: stones with dark gaps between them, the odd large pebble, drifts where
    it lies thicker, and a walkway of concrete pavers."""
    s = prm[SCALE]
    amp = amp_of(prm) * 1.6
    detail = prm[DETAIL]
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        gx = x + 0.5 * s * vnoise(x / s, y / s, c + 1)
        gy = y + 0.5 * s * vnoise(x / s, y / s, c + 2)
        ci, cj = ifloor(gx / s), ifloor(gy / s)
        r, g, b = pick(pal, h01(ci, cj, c), h01(ci, cj, c + 7), amp)
        fu, fv = gx / s - ci, gy / s - cj
        if min(min(fu, 1.0 - fu), min(fv, 1.0 - fv)) < 0.16:
            r, g, b = lerp(r, g, b, acc[0], acc[1], acc[2], 0.7)
        bi, bj = ifloor(gx / (3.0 * s)), ifloor(gy / (3.0 * s))
        big = h01(bi, bj, c + 4)
        if big > 0.9:
            t = 0.7 if big > 0.95 else 1.3
            r, g, b = pick(pal, h01(bi, bj, c + 5), 0.5, 0.0)
            r, g, b = r * t, g * t, b * t
        k = 1.0 + 0.15 * detail * vnoise(x * 0.77, y * 0.77, c + 3)
        r, g, b = r * k, g * k, b * k
        pad = _walkway(x, y, c)
        if pad >= 0.0:
            t = 0.62 * (1.0 + 0.3 * (pad - 0.5)) * (1.0 + 0.08 * vnoise(x * 15.0, y * 15.0, c + 4))
            r, g, b = t, t * 0.99, t * 0.95
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def painted_wood(lu, lv, cs, tix, pal, acc, prm, out):
    detail = prm[DETAIL]
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        k = 1.0 + 0.05 * detail * math.sin((x + y) * 90.0 + 8.0 * vnoise(x * 3.1, y * 3.1, c + 1))
        put(out, i, pal[0, 0] * k, pal[0, 1] * k, pal[0, 2] * k)


@njit(cache=True, error_model="numpy")
def wood(lu, lv, cs, tix, pal, acc, prm, out):
    n = pal.shape[0]
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        ring = 0.5 + 0.5 * math.sin(x * 60.0 + 9.0 * vnoise(x * 3.1, y * 3.1, c + 1)
                                    + 3.0 * vnoise(x * 0.77, y * 0.77, c + 2))
        r, g, b = lerp(pal[0, 0], pal[0, 1], pal[0, 2], pal[1 % n, 0], pal[1 % n, 1], pal[1 % n, 2], ring)
        r, g, b = lerp(r, g, b, acc[0], acc[1], acc[2], 0.35 * clip01(vnoise(x * 25.0, y * 25.0, c + 3)))
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def concrete(lu, lv, cs, tix, pal, acc, prm, out):
    ts = prm[TEXEL_M]
    lift_m = prm[SCALE]   # one pour's height: a line where each meets the next
    seed = int(prm[SEED])
    r0, g0, b0, r1, g1, b1 = two_colours(pal)
    ar, ag, ab = acc[0], acc[1], acc[2]
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        r, g, b = lerp(r0, g0, b0, r1, g1, b1, 0.5 + vnoise(x * 0.77, y * 0.77, c + 2))
        pores = 0.7 if h01(tix[i], seed, 3) > 0.965 else 0.0
        r, g, b = lerp(r, g, b, ar, ag, ab, max(pores, cover(y, lift_m, 0.008, ts)))
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def planks(lu, lv, cs, tix, pal, acc, prm, out):
    bw = prm[SCALE]
    ts = prm[TEXEL_M]
    amp = amp_of(prm)
    detail = prm[DETAIL]
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        row = ifloor(y / bw)
        seg = ifloor((x + 2.0 * h01(row, c, 0)) / 2.4)
        grain = 1.0 + 0.08 * detail * math.sin(y * 200.0 + 12.0 * vnoise(x * 3.1, y * 3.1, c + 1))
        r, g, b = pick(pal, h01(seg, row, c), h01(seg, row, c + 7), amp)
        r, g, b = lerp(r * grain, g * grain, b * grain, acc[0], acc[1], acc[2], cover(y, bw, 0.01, ts))
        put(out, i, r, g, b)


@njit(cache=True, error_model="numpy")
def glass(lu, lv, cs, tix, pal, acc, prm, out):
    r0, g0, b0, r1, g1, b1 = two_colours(pal)
    ar, ag, ab = acc[0], acc[1], acc[2]
    for i in range(lu.shape[0]):
        x, y, c = lu[i], lv[i], cs[i]
        t = 0.35 + 0.45 * vnoise(x * 0.77, y * 0.77, c + 2) + 0.25 * math.sin((x + 0.6 * y) * 3.0
                                                                              + 6.0 * h01(c, 0, 0))
        r, g, b = lerp(r0, g0, b0, r1, g1, b1, 0.5 + vnoise(x * 3.1, y * 3.1, c + 1))
        r, g, b = lerp(r, g, b, ar, ag, ab, 0.45 * t)
        put(out, i, r, g, b)


PATTERNS: dict[str, Callable] = {
    "brick": brick, "siding": siding, "stucco": stucco, "stone": stone,
    "board_batten": board_batten, "shingle": shingle, "timber": timber, "panel": panel,
    "clay_tile": clay_tile, "roof_shingle": roof_shingle, "slate": slate,
    "metal_seam": metal_seam, "membrane": membrane, "gravel": gravel, "painted_wood": painted_wood,
    "wood": wood, "concrete": concrete, "planks": planks, "glass": glass,
}


def paint_material(pattern: str, lu, lv, cs, tix, pal, acc, prm) -> np.ndarray:
    """Texels of one material in the pattern named ``pattern`` (a key of :data:`PATTERNS`),
    finished: (3, N) float32 in [0, 1]. Arguments as the module docstring gives them."""
    base = np.empty((3, len(lu)), dtype=np.float64)
    PATTERNS[pattern](lu, lv, cs, tix, pal, acc, prm, base)
    out = np.empty((3, len(lu)), dtype=np.float32)
    finish(lu, lv, cs, tix, prm, base, out)
    return out
