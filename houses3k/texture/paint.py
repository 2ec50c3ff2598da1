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

from typing import Any

import numpy as np

from houses3k.core.seeding import derive_seed, rng_for
from houses3k.core.version import GENERATOR_VERSION
from houses3k.model.house import House
from houses3k.model.ids import HouseId
from houses3k.model.materials import MATERIALS
from houses3k.model.vocabulary import Vocabulary
from houses3k.texture.patterns import PATTERNS, _Ctx, _hash, _hex, _noise_field
from houses3k.texture.uvmap import Atlas, build_atlas

DEFAULT_TEXELS_PER_M = 25.0   # 4 cm a texel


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
