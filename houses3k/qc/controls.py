"""Known-bad textures that the texture QC must fail: its controls.

A control is a QC house with its atlas replaced by something structure from motion should not
reconstruct: one patch of the atlas repeated over the whole atlas (a texture that repeats, at a
period in metres on the surface), the atlas at a fraction of its contrast (a texture that lacks
detail), or no texture at all (flat grey). The geometry, views and ground truth are the house's
own, so a control differs from its house in the texture alone. Each control is a function of the
house, looked up by name in :data:`CONTROLS`.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np

#: The periods (m) of the repeating-patch controls, between a brick course's few and a storey.
TILE_PERIODS_M = (0.5, 1.0, 2.0)
#: The share of its contrast that the low-contrast control keeps.
LOW_CONTRAST = 0.25


def atlas_layout(house):
    """The house's chart layout: cached on its geometry by :func:`~houses3k.texture.paint.texture_house`."""
    tpm = float(house.meta["texture"]["texels_per_m"])
    atlas = house.geometry.__dict__.get("_atlas_cache", {}).get(tpm)
    if atlas is None:
        raise ValueError(f"{house.id}: no atlas layout at {tpm:g} texels/m (build the house with build_house)")
    return atlas, tpm


def chart_mask(atlas, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) bool: the texels inside a chart (the rest of the atlas is never sampled)."""
    mask = np.zeros(shape, dtype=bool)
    for x0, y0, w, h in zip(atlas.x0.tolist(), atlas.y0.tolist(), atlas.w.tolist(), atlas.h.tolist(), strict=True):
        mask[y0:y0 + h, x0:x0 + w] = True
    return mask


def tiled_patch(house, period_m: float):
    """The house with one square patch of its atlas, ``period_m`` on a side, tiled over the whole
    atlas. The patch is the middle of the largest chart at the atlas's full texel density (a
    wall or a roof plane), so it repeats every ``period_m`` on every surface at that density."""
    from houses3k.texture.uvmap import PAD_TEXELS  # numba: the CLI lists the controls without it

    atlas, tpm = atlas_layout(house)
    side = max(2, int(round(period_m * tpm)))
    full = np.flatnonzero(np.isclose(atlas.density, tpm))
    pool = full if len(full) else np.arange(len(atlas.x0))
    c = int(pool[np.argmax((atlas.w[pool] - 2 * PAD_TEXELS) * (atlas.h[pool] - 2 * PAD_TEXELS))])
    img = house.texture
    H, W = img.shape[:2]
    # the patch centred on the chart; clamped to the atlas where the chart is smaller than it
    x = int(np.clip(atlas.x0[c] + atlas.w[c] // 2 - side // 2, 0, max(0, W - side)))
    y = int(np.clip(atlas.y0[c] + atlas.h[c] // 2 - side // 2, 0, max(0, H - side)))
    patch = img[y:y + side, x:x + side]
    reps = (-(-H // patch.shape[0]), -(-W // patch.shape[1]), 1)
    return replace(house, texture=np.ascontiguousarray(np.tile(patch, reps)[:H, :W]))


def low_contrast(house, keep: float = LOW_CONTRAST):
    """The house with its atlas at ``keep`` of its contrast: every texel pulled towards the mean
    colour of the charts."""
    atlas, _ = atlas_layout(house)
    img = house.texture.astype(np.float64)
    mean = img[chart_mask(atlas, img.shape[:2])].mean(axis=0)
    out = np.clip(np.rint(mean + keep * (img - mean)), 0, 255).astype(np.uint8)
    return replace(house, texture=out)


def flat_grey(house):
    """The house without a texture: the renderer shades it plain grey."""
    return replace(house, texture=None)


def _tiled(period_m: float) -> Callable:
    def make(house):
        return tiled_patch(house, period_m)
    make.__doc__ = f"one patch of the atlas repeated every {period_m:g} m"
    return make


#: Control name -> function of a house giving the control house.
CONTROLS: dict[str, Callable] = {
    **{f"tiled_{p:g}m": _tiled(p) for p in TILE_PERIODS_M},
    f"contrast_{LOW_CONTRAST:g}": low_contrast,
    "flat_grey": flat_grey,
}


def control_house(house, name: str):
    """Control ``name`` (a key of :data:`CONTROLS`) of ``house``."""
    try:
        make = CONTROLS[name]
    except KeyError:
        raise ValueError(f"unknown QC control {name!r}; the controls are {', '.join(CONTROLS)}") from None
    return make(house)
