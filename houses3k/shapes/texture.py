"""A shape painted with one of the project's texture sets, as a house of that set is painted.

The shape's faces that look up (normal within about 45 degrees of the vertical) take the roof
material and the rest the wall material; the charts, the atlas and the paints are the houses'
(:mod:`houses3k.texture`). The paints are those the vocabulary gives house
``BAT<b>_SET<s>_HOUSE<n>`` with ``b`` and ``n`` taken from the shape's index, so a shape's five sets
take five distinct wall paints, as a geometry's five houses do, and a texture seed derived from the
shape's id and set keeps every chart's pattern its own. The shape's body and ground truth are the
untextured shape's: the set changes only what a camera sees.
"""
from __future__ import annotations

import numpy as np

from groundwork.seeding import derive_seed
from houses3k.model.ids import N_BATCHES, N_HOUSES, HouseId
from houses3k.model.materials import MATERIALS
from houses3k.model.vocabulary import load_vocabulary
from houses3k.shapes.shape import Shape
from houses3k.texture.paint import DEFAULT_TEXELS_PER_M, choose_paints, paint_atlas
from houses3k.texture.uvmap import build_atlas

#: Faces whose unit normal's vertical part exceeds this are painted as roof.
ROOF_NORMAL_Z = 0.7


def paint_house_of(shape: Shape, texture_set: str) -> HouseId:
    """The house whose paints shape ``shape`` takes in ``texture_set`` (A-E)."""
    return HouseId(1 + shape.id.index % N_BATCHES, texture_set, 1 + shape.id.index % N_HOUSES)


def texture_shape(shape: Shape, texture_set: str, texels_per_m: float | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Paint ``shape`` with texture set ``texture_set`` at ``texels_per_m`` (default: the houses'
    dataset density): its per-corner UVs (F, 3, 2) float32, the atlas (H, W, 3) uint8 sRGB and each
    face's material index (F,)."""
    texels_per_m = texels_per_m or DEFAULT_TEXELS_PER_M
    tri = shape.vertices[shape.faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    material = np.where(n[:, 2] > ROOF_NORMAL_Z, MATERIALS.index("roof"), MATERIALS.index("wall")).astype(np.int64)
    atlas = build_atlas(shape.vertices, shape.faces, n, material, np.zeros(len(shape.faces), dtype=np.int64),
                        texels_per_m)
    vocab = load_vocabulary()
    hid = paint_house_of(shape, texture_set)
    paints = choose_paints(vocab, hid, shape.id.seed)
    image = paint_atlas(atlas, MATERIALS, paints, vocab, derive_seed(shape.id.seed, "shape-texture", shape.id.name,
                                                                      texture_set))
    return atlas.uv, image, material
