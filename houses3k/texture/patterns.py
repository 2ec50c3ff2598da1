"""Material patterns drawn in chart-local metres: brick, siding, stucco, stone, board-and-batten,
shingle, timber, panels, clay tile, roof shingle, slate, metal seams, membrane, painted wood,
wood, concrete, planks and glass.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from PIL import Image

Field = np.ndarray


def _hash(*ints: np.ndarray) -> np.ndarray:
    """Deterministic hash of integer arrays to float32 in [0, 1)."""
    h = np.full(np.shape(ints[0]), 0x9E3779B9, dtype=np.uint32)
    with np.errstate(over="ignore"):
        for a in ints:
            h = (h ^ np.asarray(a).astype(np.int64).astype(np.uint32)) * np.uint32(0x85EBCA6B)
            h ^= h >> np.uint32(13)
            h = h * np.uint32(0xC2B2AE35)
            h ^= h >> np.uint32(16)
    return (h >> np.uint32(8)).astype(np.float32) / np.float32(1 << 24)


def _hex(c: str) -> np.ndarray:
    return np.array([int(c[i:i + 2], 16) for i in (1, 3, 5)], dtype=np.float32) / 255.0


def _noise_field(rng: np.random.Generator, height: int, width: int, cell: int,
                 stretch: tuple[int, int] = (1, 1)) -> Field:
    """(height, width) smooth value noise in [-1, 1] with features of about ``cell`` texels."""
    gh = max(2, height // (cell * stretch[0]) + 2)
    gw = max(2, width // (cell * stretch[1]) + 2)
    grid = rng.random((gh, gw), dtype=np.float32) * 2 - 1
    img = Image.fromarray(grid, mode="F").resize((width, height), Image.BICUBIC)
    return np.asarray(img, dtype=np.float32)


def _cover(x: np.ndarray, period, width: float, ts: float) -> np.ndarray:
    """Share of each texel (size ``ts`` m, centre ``x``) covered by lines of ``width`` that
    start every ``period`` m: box-filtered joints, so thin mortar does not alias."""
    f = np.mod(x - width / 2, period)
    d = np.minimum(f, period - f)   # distance to the nearest line centre
    return np.clip((ts + width) / 2 - d, 0.0, min(ts, width)) * (1.0 / ts)


class _Ctx:
    """What a pattern gets: texel coordinates (m), chart seeds, noise fields, its paint."""

    def __init__(self, lu, lv, cs, noise, paint, detail, texel_m):
        self.lu, self.lv, self.cs, self.noise, self.detail = lu, lv, cs, noise, detail
        self.ts = texel_m
        self.pal = np.stack([_hex(c) for c in paint["colors"]])
        self.accent = _hex(paint["accent"])
        self.scale = paint["scale_m"]

    def pick(self, *keys: np.ndarray, salt: int = 0) -> np.ndarray:
        """A palette colour per element, brightness-jittered by the element's hash."""
        h = _hash(*keys, self.cs, np.full_like(keys[0], salt))
        idx = np.minimum((h * len(self.pal)).astype(np.int64), len(self.pal) - 1)
        j = _hash(*keys, self.cs, np.full_like(keys[0], salt + 7))
        return self.pal[idx] * (1.0 + self.detail * 0.22 * (j[:, None] - 0.5))

    def mix(self, base: np.ndarray, other: np.ndarray, t: np.ndarray) -> np.ndarray:
        t = np.clip(t, 0, 1)[:, None]
        return base * (1 - t) + other * t

    def joint(self, base: np.ndarray, cover: np.ndarray, shade: float = 1.0) -> np.ndarray:
        """``base`` with the accent colour laid over by ``cover``."""
        return self.mix(base, (self.accent * shade)[None, :], cover)


def _brick(c: _Ctx) -> np.ndarray:
    bl, bh, mortar = c.scale, c.scale * 0.325, 0.011
    row = np.floor(c.lv / bh).astype(np.int64)
    uu = c.lu + (row % 2) * 0.5 * bl
    col = np.floor(uu / bl).astype(np.int64)
    cover = np.maximum(_cover(uu, bl, mortar, c.ts), _cover(c.lv, bh, mortar, c.ts))
    return c.joint(c.pick(col, row), cover, 0.9 + 0.2 * float(c.detail > 0))


def _siding(c: _Ctx) -> np.ndarray:
    bh = c.scale
    row = np.floor(c.lv / bh).astype(np.int64)
    fv = (c.lv - row * bh) / bh
    seg_len = 2.4 + 2.0 * _hash(row, c.cs)
    uu = c.lu + 3.0 * _hash(row, c.cs, row)
    seg = np.floor(uu / seg_len).astype(np.int64)
    shade = 1.0 - 0.45 * np.clip(1.0 - fv / 0.14, 0, 1) + 0.06 * np.clip((fv - 0.8) / 0.2, 0, 1)
    return c.joint(c.pick(seg, row) * shade[:, None], _cover(uu, seg_len, 0.012, c.ts))


def _stucco(c: _Ctx) -> np.ndarray:
    base = c.mix(c.pal[0][None, :].repeat(len(c.lu), 0), c.pal[1 % len(c.pal)][None, :],
                 0.5 + 0.8 * c.noise["coarse"])
    base = c.mix(base, c.pal[2 % len(c.pal)][None, :], 0.5 + 0.8 * c.noise["mid"])
    trowel = 0.08 * c.detail * np.sin(c.lu * 9.0 + 6.0 * c.noise["mid"]) * c.noise["coarse"]
    return base * (1.0 + trowel[:, None] + 0.1 * c.detail * c.noise["fine"][:, None])


def _stone(c: _Ctx) -> np.ndarray:
    rh = c.scale * 0.7
    row = np.floor(c.lv / rh).astype(np.int64)
    length = c.scale * (0.8 + 0.9 * _hash(row, c.cs, row * 3))
    uu = c.lu + c.scale * 2.0 * _hash(row, c.cs)
    col = np.floor(uu / length).astype(np.int64)
    fu, fv = uu - col * length, c.lv - row * rh
    d_edge = np.minimum.reduce([fu, length - fu, fv, rh - fv])
    wobble = 0.012 * (1 + c.noise["fine"])
    col_ = c.pick(col, row) * (1.0 - 0.25 * np.clip(0.05 - d_edge, 0, 0.05)[:, None] / 0.05)
    return np.where((d_edge < 0.018 + wobble)[:, None], c.accent, col_)


def _board_batten(c: _Ctx) -> np.ndarray:
    bw = c.scale
    col = np.floor(c.lu / bw).astype(np.int64)
    grain = 1.0 + 0.07 * c.detail * np.sin(c.lu * 140.0 + 10.0 * c.noise["mid"] + 3.0 * c.noise["fine"])
    out = c.pick(col) * grain[:, None]
    out = out * (1.0 + 0.12 * _cover(c.lu, bw, 0.055, c.ts))[:, None]
    return c.joint(out, _cover(c.lu - 0.055, bw, 0.025, c.ts))


def _shingle(c: _Ctx) -> np.ndarray:
    rh = c.scale * 0.6
    row = np.floor(c.lv / rh).astype(np.int64)
    fv = (c.lv - row * rh) / rh
    width = c.scale * (0.6 + 0.9 * _hash(row, c.cs, row + 11))
    uu = c.lu + width * _hash(row, c.cs)
    col = np.floor(uu / width).astype(np.int64)
    out = c.pick(col, row) * (1.0 - 0.35 * np.clip(1 - fv / 0.18, 0, 1))[:, None]
    return c.joint(out, _cover(uu, width, 0.012, c.ts))


def _timber(c: _Ctx) -> np.ndarray:
    bh = c.scale
    row = np.floor(c.lv / bh).astype(np.int64)
    seg = np.floor((c.lu + 2.0 * _hash(row, c.cs)) / (1.8 + 1.5 * _hash(row, c.cs, row))).astype(np.int64)
    grain = 1.0 + 0.09 * c.detail * np.sin(c.lv * 180.0 + 14.0 * c.noise["mid"] + 2.0 * c.noise["fine"])
    return c.joint(c.pick(seg, row) * grain[:, None], _cover(c.lv, bh, 0.01, c.ts))


def _panel(c: _Ctx) -> np.ndarray:
    pw, ph = c.scale, c.scale * 2.5
    col = np.floor(c.lu / pw).astype(np.int64)
    row = np.floor(c.lv / ph).astype(np.int64)
    fu, fv = c.lu - col * pw, c.lv - row * ph
    dots = ((np.minimum(fu, pw - fu) - 0.08) ** 2 + (np.minimum(fv, ph - fv) - 0.08) ** 2) < 0.02 ** 2
    cover = np.maximum(_cover(c.lu, pw, 0.015, c.ts), _cover(c.lv, ph, 0.015, c.ts))
    return c.joint(c.pick(col, row), np.maximum(cover, dots * 0.8))


def _clay_tile(c: _Ctx) -> np.ndarray:
    tw, th = c.scale, c.scale * 0.8
    row = np.floor(c.lv / th).astype(np.int64)
    uu = c.lu + (row % 2) * 0.5 * tw
    col = np.floor(uu / tw).astype(np.int64)
    fu, fv = (uu - col * tw) / tw, (c.lv - row * th) / th
    shade = (0.72 + 0.28 * np.sin(np.pi * fu)) * (1.0 - 0.4 * np.clip(1 - fv / 0.15, 0, 1))
    return c.pick(col, row) * shade[:, None]


def _roof_shingle(c: _Ctx) -> np.ndarray:
    tw, th = c.scale, c.scale * 0.43
    row = np.floor(c.lv / th).astype(np.int64)
    uu = c.lu + tw * (0.5 * (row % 2) + 0.25 * _hash(row, c.cs))
    col = np.floor(uu / tw).astype(np.int64)
    fv = (c.lv - row * th) / th
    out = c.pick(col, row) * (1.0 + 0.25 * c.detail * c.noise["fine"])[:, None]
    out = out * (1.0 - 0.45 * np.clip(1 - fv / 0.12, 0, 1))[:, None]
    return c.joint(out, _cover(uu, tw, 0.012, c.ts) * (fv < 0.55))


def _slate(c: _Ctx) -> np.ndarray:
    th = c.scale * 0.5
    row = np.floor(c.lv / th).astype(np.int64)
    tw = c.scale * 0.6 * (0.8 + 0.4 * _hash(row, c.cs, row + 5))
    uu = c.lu + tw * _hash(row, c.cs)
    col = np.floor(uu / tw).astype(np.int64)
    fv = (c.lv - row * th) / th
    out = c.pick(col, row) * (1.0 - 0.35 * np.clip(1 - fv / 0.1, 0, 1))[:, None]
    return c.joint(out, _cover(uu, tw, 0.01, c.ts))


def _metal_seam(c: _Ctx) -> np.ndarray:
    pw = c.scale
    col = np.floor(c.lu / pw).astype(np.int64)
    out = c.pick(col) * (1.0 + 0.12 * c.detail * c.noise["streak"])[:, None]
    lit = _cover(c.lu, pw, 0.02, c.ts)
    out = out * (1.0 + 0.35 * lit)[:, None]
    return c.joint(out, _cover(c.lu - 0.02, pw, 0.02, c.ts))


def _membrane(c: _Ctx) -> np.ndarray:
    g = c.scale
    iu = np.floor(c.lu / g).astype(np.int64)
    iv = np.floor(c.lv / g).astype(np.int64)
    out = c.pick(iu, iv) * (1.0 + 0.25 * c.noise["coarse"])[:, None]
    seam = (np.abs(c.lu - np.round(c.lu)) < 0.015)
    return np.where(seam[:, None], c.accent, out)


def _painted_wood(c: _Ctx) -> np.ndarray:
    grain = 1.0 + 0.05 * c.detail * np.sin((c.lu + c.lv) * 90.0 + 8.0 * c.noise["mid"])
    return c.pal[0][None, :] * (grain + 0.08 * c.detail * c.noise["fine"])[:, None]


def _wood(c: _Ctx) -> np.ndarray:
    ring = 0.5 + 0.5 * np.sin(c.lu * 60.0 + 9.0 * c.noise["mid"] + 3.0 * c.noise["coarse"])
    base = c.mix(c.pal[0][None, :].repeat(len(c.lu), 0), c.pal[1 % len(c.pal)][None, :], ring)
    return c.mix(base, c.accent[None, :], 0.35 * np.clip(c.noise["fine"], 0, 1))


def _concrete(c: _Ctx) -> np.ndarray:
    base = c.mix(c.pal[0][None, :].repeat(len(c.lu), 0), c.pal[1 % len(c.pal)][None, :],
                 0.5 + c.noise["coarse"])
    pores = (c.noise["fine"] > 0.93).astype(np.float32) * 0.7
    return c.joint(base, np.maximum(pores, _cover(c.lv, c.scale, 0.008, c.ts)))


def _planks(c: _Ctx) -> np.ndarray:
    bw = c.scale
    row = np.floor(c.lv / bw).astype(np.int64)
    seg = np.floor((c.lu + 2.0 * _hash(row, c.cs)) / 2.4).astype(np.int64)
    grain = 1.0 + 0.08 * c.detail * np.sin(c.lv * 200.0 + 12.0 * c.noise["mid"])
    return c.joint(c.pick(seg, row) * grain[:, None], _cover(c.lv, bw, 0.01, c.ts))


def _glass(c: _Ctx) -> np.ndarray:
    t = 0.35 + 0.45 * c.noise["coarse"] + 0.25 * np.sin((c.lu + 0.6 * c.lv) * 3.0 + 6.0 * _hash(c.cs))
    base = c.mix(c.pal[0][None, :].repeat(len(c.lu), 0), c.pal[1 % len(c.pal)][None, :], 0.5 + c.noise["mid"])
    return c.mix(base, c.accent[None, :], 0.45 * t)


PATTERNS: dict[str, Callable[[_Ctx], np.ndarray]] = {
    "brick": _brick, "siding": _siding, "stucco": _stucco, "stone": _stone,
    "board_batten": _board_batten, "shingle": _shingle, "timber": _timber, "panel": _panel,
    "clay_tile": _clay_tile, "roof_shingle": _roof_shingle, "slate": _slate,
    "metal_seam": _metal_seam, "membrane": _membrane, "painted_wood": _painted_wood,
    "wood": _wood, "concrete": _concrete, "planks": _planks, "glass": _glass,
}
