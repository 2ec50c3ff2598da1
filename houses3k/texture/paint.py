"""Procedural, non-repeating textures painted into each house's UV atlas (numba kernels).

Each material of a house takes a paint (``assets/modules/paints.toml``); its pattern (bricks,
siding, render, tiles, standing seams, membrane sheets, ...) is drawn in the chart's own metric
coordinates (:mod:`houses3k.texture.patterns`), with per-element colour from a hash of the
element's index and the chart, so no two elements or charts are alike, and the wear real
surfaces carry: grain, mottling, dirt spots and stains, weathering streaks on walls.
``detail`` scales all variation; ``contrast`` (the texture QC's redesign) makes the wear heavier
and lifts the darkest tones off black, so a dark membrane shows its own seams and patches;
``flat=True`` paints each material in one plain colour (the untextured control of the QC).
"""
from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from groundwork.seeding import derive_seed, rng_for
from houses3k.model.house import House
from houses3k.model.ids import HouseId
from houses3k.model.materials import MATERIALS
from houses3k.model.vocabulary import Vocabulary
from houses3k.texture.patterns import CONTRAST, DETAIL, N_PARAMS, SCALE, SEED, TEXEL_M, WALL, paint_material
from houses3k.texture.uvmap import Atlas, build_atlas
from houses3k.version import GENERATOR_VERSION

DEFAULT_TEXELS_PER_M = 50.0   # 2 cm a texel


#: Which paint group each material draws from.
MATERIAL_GROUP = {"wall": "wall", "wall_alt": "wall", "roof": "roof", "trim": "trim",
                  "frame": "trim", "sill": "trim", "shutter": "door", "glass": "glass",
                  "door": "door", "garage_door": "trim", "plinth": "plinth",
                  "chimney": "wall", "floor": "floor", "column": "trim", "railing": "trim"}


def choose_paints(vocab: Vocabulary, hid: HouseId, seed: int, variant: int = 0) -> dict[str, str]:
    """Paint name per material for one house: the 5 sets of a geometry take distinct wall
    paints and, as far as the batch's roof paints go, distinct roof paints (per-geometry
    permutations of the batch's lists; a redesign's ``variant`` shifts the roof along its
    permutation), the rest from the house's stream."""
    style = vocab.batches[hid.batch]
    walls = list(style["wall_paints"])
    perm = rng_for(seed, "wall-paints", hid.batch, hid.number).permutation(len(walls))
    roofs = list(style["roof_paints"])
    roof_perm = rng_for(seed, "roof-paints", hid.batch, hid.number).permutation(len(roofs))
    rng = rng_for(seed, "paints", str(hid), variant)
    wall = walls[int(perm[hid.set_index])]
    roof = roofs[int(roof_perm[(hid.set_index + variant) % len(roofs)])]
    alt_choices = [w for w in walls if w != wall]
    pick = lambda names: names[int(rng.integers(len(names)))]   # noqa: E731
    paints = {"wall": wall, "wall_alt": pick(alt_choices), "roof": roof,
              "trim": pick(style["trim_paints"]), "door": pick(style["door_paints"]),
              "plinth": pick(style["plinth_paints"]), "floor": pick(style["floor_paints"]),
              "glass": pick(style["glass_paints"])}
    brickish = [w for w in walls if vocab.paints["wall"][w]["pattern"] in ("brick", "stone")]
    paints["chimney"] = wall if wall in brickish else (brickish[0] if brickish else "red_brick")
    out = {}
    for mat, group in MATERIAL_GROUP.items():
        out[mat] = paints.get(mat, paints[group])
    return out


def _hex(c: str) -> np.ndarray:
    return np.array([int(c[i:i + 2], 16) for i in (1, 3, 5)], dtype=np.float32) / 255.0


def _chart_seeds(n_charts: int, texture_seed: int) -> np.ndarray:
    """(C,) int64 per-chart seeds in [0, 2**24): no two charts' elements or noise alike."""
    with np.errstate(over="ignore"):
        h = (np.arange(n_charts, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)
             + np.uint64(texture_seed % (1 << 63)) * np.uint64(0xBF58476D1CE4E5B9))
        h ^= h >> np.uint64(31)
        h *= np.uint64(0x94D049BB133111EB)
        h ^= h >> np.uint64(29)
    return (h >> np.uint64(40)).astype(np.int64)


@njit(cache=True)
def _put_texels(out, flat, image):
    """``image[flat] = (out.T * 255 + 0.5).astype(np.uint8)`` in one pass, in float32 as numpy
    computes it (the same bytes), without the temporaries and the row gather-scatter.
    ``out`` (3, N) float32 in [0, 1], ``flat`` (N,) rows of ``image`` (H * W, 3) uint8."""
    k255 = np.float32(255.0)
    half = np.float32(0.5)
    for i in range(flat.shape[0]):
        row = flat[i]
        for c in range(3):
            image[row, c] = np.uint8(out[c, i] * k255 + half)


def paint_atlas(atlas: Atlas, material_names: tuple[str, ...], paints: dict[str, str],
                vocab: Vocabulary, texture_seed: int, detail: float = 1.0,
                flat_colors: bool = False, contrast: float = 0.0) -> np.ndarray:
    """Paint ``atlas``: (height, width, 3) uint8 sRGB."""
    H, W = atlas.height, atlas.width
    flat, chart, lu, lv, bounds = atlas.texels   # shared by the 5 sets of a geometry
    cs = _chart_seeds(len(atlas.x0), texture_seed)[chart]
    image = np.full((H * W, 3), 128, dtype=np.uint8)
    for mi, (s0, s1) in bounds.items():
        name = material_names[mi]
        group = MATERIAL_GROUP[name]
        paint = vocab.paints[group][paints[name]]
        if flat_colors:
            out = np.repeat(_hex(paint["colors"][0])[:, None], s1 - s0, axis=1)
        else:
            pal = np.stack([_hex(c) for c in paint["colors"]])
            prm = np.zeros(N_PARAMS, dtype=np.float64)
            prm[SCALE], prm[DETAIL], prm[CONTRAST] = paint["scale_m"], detail, contrast
            prm[TEXEL_M], prm[WALL] = 1.0 / atlas.texels_per_m, float(group == "wall")
            prm[SEED] = (texture_seed ^ (mi * 0x9E3779B1)) % (1 << 31)
            out = paint_material(paint["pattern"], lu[s0:s1], lv[s0:s1], cs[s0:s1], flat[s0:s1], pal,
                                 _hex(paint["accent"]), prm)
        _put_texels(out, flat[s0:s1], image)
    return image.reshape(H, W, 3)


def texture_house(hid: HouseId, geometry, vocab: Vocabulary, seed: int = 0, detail: float = 1.0,
                  variant: int = 0, texels_per_m: float = DEFAULT_TEXELS_PER_M, flat: bool = False,
                  contrast: float = 0.0):
    """Texture ``geometry`` as house ``hid``: returns a :class:`houses3k.builder.House`."""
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
