"""Procedural, non-repeating textures painted into each house's UV atlas (numpy + Pillow).

Each material of a house takes a paint (``assets/modules/paints.toml``); its pattern (bricks,
siding, tiles, shingles, wood grain, ...) is drawn in the chart's own metric coordinates, with
per-element colour from a hash of the element's index and the chart, so no two elements or
charts are alike. On top, noise at four scales (about 8 cm, 30 cm, 1.3 m and 5 m), stains and,
on walls, vertical weathering streaks: detail at several scales, which is what
structure-from-motion needs. ``detail`` scales all variation (the texture QC raises it);
``contrast`` adds variation of a fixed size and lifts the darkest tones (the QC's fix for dark,
flat paints, where multiplied variation stays dark and flat);
``flat=True`` paints each material in one plain colour (the untextured control of the QC).
"""
from __future__ import annotations

from typing import Any, Callable

import numpy as np
from PIL import Image

from houses3k.naming import HouseId
from houses3k.seeding import derive_seed
from houses3k.uvmap import Atlas, build_atlas
from houses3k.version import GENERATOR_VERSION
from houses3k.vocabulary import Vocabulary

DEFAULT_TEXELS_PER_M = 25.0   # 4 cm a texel

#: Which paint group each material draws from.
MATERIAL_GROUP = {"wall": "wall", "wall_alt": "wall", "roof": "roof", "trim": "trim",
                  "frame": "trim", "sill": "trim", "shutter": "door", "glass": "glass",
                  "door": "door", "garage_door": "trim", "plinth": "plinth",
                  "chimney": "wall", "floor": "floor", "column": "trim", "railing": "trim"}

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


def choose_paints(vocab: Vocabulary, hid: HouseId, seed: int, variant: int = 0) -> dict[str, str]:
    """Paint name per material for one house: the 5 sets of a geometry take distinct wall
    paints (a per-geometry permutation of the batch's list), the rest from the house's stream."""
    from houses3k.seeding import rng_for

    style = vocab.batches[hid.batch]
    walls = list(style["wall_paints"])
    perm = rng_for(seed, "wall-paints", hid.batch, hid.number).permutation(len(walls))
    rng = rng_for(seed, "paints", str(hid), variant)
    wall = walls[int(perm[hid.set_index])]
    alt_choices = [w for w in walls if w != wall]
    pick = lambda names: names[int(rng.integers(len(names)))]   # noqa: E731
    paints = {"wall": wall, "wall_alt": pick(alt_choices), "roof": pick(style["roof_paints"]),
              "trim": pick(style["trim_paints"]), "door": pick(style["door_paints"]),
              "plinth": pick(style["plinth_paints"]), "floor": pick(style["floor_paints"]),
              "glass": pick(style["glass_paints"])}
    brickish = [w for w in walls if vocab.paints["wall"][w]["pattern"] in ("brick", "stone")]
    paints["chimney"] = wall if wall in brickish else (brickish[0] if brickish else "red_brick")
    out = {}
    for mat, group in MATERIAL_GROUP.items():
        out[mat] = paints.get(mat, paints[group])
    return out


def paint_atlas(atlas: Atlas, material_names: tuple[str, ...], paints: dict[str, str],
                vocab: Vocabulary, texture_seed: int, detail: float = 1.0,
                flat_colors: bool = False, contrast: float = 0.0) -> np.ndarray:
    """Paint ``atlas``: (height, width, 3) uint8 sRGB."""
    rng = np.random.Generator(np.random.PCG64(texture_seed))
    H, W = atlas.height, atlas.width
    flat, chart, lu, lv, bounds = atlas.texels   # shared by the 5 sets of a geometry
    n = len(flat)
    fine = rng.random(n, dtype=np.float32) * 2 - 1
    fields = {name: _noise_field(rng, H, W, cell, stretch).reshape(-1)[flat]
              for name, cell, stretch in (("mid", 8, (1, 1)), ("coarse", 32, (1, 1)),
                                          ("large", 128, (1, 1)), ("streak", 6, (12, 1)))}
    fields["fine"] = fine
    chart_seed = (_hash(np.arange(len(atlas.x0)), np.full(len(atlas.x0), texture_seed % (1 << 31)))
                  * (1 << 24)).astype(np.int64)
    out = np.empty((n, 3), dtype=np.float32)
    for mi, (s0, s1) in bounds.items():
        name = material_names[mi]
        group = MATERIAL_GROUP[name]
        paint = vocab.paints[group][paints[name]]
        if flat_colors:
            out[s0:s1] = _hex(paint["colors"][0])
            continue
        noise = {k: f[s0:s1] for k, f in fields.items()}
        ctx = _Ctx(lu[s0:s1], lv[s0:s1], chart_seed[chart[s0:s1]], noise, paint, detail,
                   1.0 / atlas.texels_per_m)
        col = PATTERNS[paint["pattern"]](ctx)
        vary = 1.0 + detail * (0.07 * noise["fine"] + 0.06 * noise["mid"] + 0.08 * noise["coarse"])
        stain = np.clip(noise["large"] * 1.6 - 0.45, 0, 1) * 0.25 * detail
        col *= (vary - stain)[:, None]
        if group == "wall":
            col *= (1.0 - 0.12 * detail * np.clip(noise["streak"], 0, 1))[:, None]
        if contrast > 0:
            # multiplied variation of a near-black membrane is a few grey levels, and speckle at
            # the texel scale aliases from view to view. SIFT's difference-of-Gaussians finds
            # blobs: light and dark patches of 0.3-1.3 m with crisp edges, of a size that does
            # not depend on the paint, on tones lifted off black
            floor = min(0.3, 0.15 * contrast)
            col = floor + col * (1.0 - floor)
            blobs = (np.clip((noise["mid"] - 0.35) * 5, 0, 1) - np.clip((-noise["mid"] - 0.35) * 5, 0, 1)
                     + 0.6 * (np.clip((noise["coarse"] - 0.4) * 5, 0, 1) - np.clip((-noise["coarse"] - 0.4) * 5, 0, 1)))
            col += (contrast * 0.12 * blobs)[:, None]
        out[s0:s1] = col
    image = np.full((H * W, 3), 128, dtype=np.uint8)
    image[flat] = (np.clip(out, 0, 1) * 255 + 0.5).astype(np.uint8)
    return image.reshape(H, W, 3)


def texture_house(hid: HouseId, geometry, vocab: Vocabulary, seed: int = 0, detail: float = 1.0,
                  variant: int = 0, texels_per_m: float = DEFAULT_TEXELS_PER_M, flat: bool = False,
                  contrast: float = 0.0):
    """Texture ``geometry`` as house ``hid``: returns a :class:`houses3k.house.House`."""
    from houses3k.house import MATERIALS, House

    cache = geometry.__dict__.setdefault("_atlas_cache", {})
    atlas = cache.get(texels_per_m)
    if atlas is None:
        atlas = build_atlas(geometry.vertices, geometry.faces, geometry.face_normals,
                            geometry.face_material, geometry.face_part, texels_per_m)
        cache[texels_per_m] = atlas
    paints = choose_paints(vocab, hid, seed, variant)
    tseed = derive_seed(seed, "texture", str(hid), variant)
    image = paint_atlas(atlas, MATERIALS, paints, vocab, tseed, detail=detail, flat_colors=flat, contrast=contrast)
    used = sorted({MATERIALS[i] for i in np.unique(geometry.face_material).tolist()})
    lo, hi = geometry.bounds
    meta: dict[str, Any] = {
        "id": str(hid), "batch": hid.batch, "set": hid.set, "geometry": hid.number,
        "seed": seed, "geometry_seed": geometry.design.seed, "texture_seed": tseed,
        "generator_version": GENERATOR_VERSION,
        "style": geometry.design.summary(),
        "dimensions_m": [round(float(x), 6) for x in (hi - lo)],
        "bounds_m": [[round(float(x), 6) for x in lo], [round(float(x), 6) for x in hi]],
        "triangles": int(len(geometry.faces)), "vertices": int(len(geometry.vertices)),
        "genus": geometry.genus, "volume_m3": round(geometry.volume_m3, 6),
        "surface_area_m2": round(geometry.area_m2, 6),
        "materials": used, "paints": {m: paints[m] for m in used},
        "texture": {"width": atlas.width, "height": atlas.height, "texels_per_m": texels_per_m,
                    "charts": int(len(atlas.x0)), "detail": detail, "variant": variant, "flat": flat},
    }
    if contrast:   # absent at 0, so houses the QC left alone keep their bytes
        meta["texture"]["contrast"] = contrast
    return House(id=hid, geometry=geometry, uv=atlas.uv, texture=image, face_chart=atlas.face_chart,
                 paints=paints, meta=meta)
