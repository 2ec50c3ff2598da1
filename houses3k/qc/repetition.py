"""How much of a house's texture is a copy of another part of it: the QC's repetition figure.

Structure from motion fails on a texture that repeats because a feature's match is ambiguous, but
with a circle of 108 views, each seeing a repeat among unique surroundings, it can still
reconstruct a texture whose period is a metre or two: the SfM criteria alone pass such a house
(docs/qc.md). The repetition figure looks at the texture itself. It is the largest normalized
cross-correlation of the atlas's fine detail with itself, over the shifts of
:data:`MIN_SHIFT_M`-:data:`MAX_SHIFT_M` on the surface (at the atlas's full texel density) at
which the shifted charts still overlap by :data:`MIN_OVERLAP` of their texels.

The fine detail is the grey level minus its Gaussian blur (sigma :data:`HIGHPASS_SIGMA_TEXELS`):
a generated wall is a regular lattice (courses, boards, tiles) with a grain of its own in every
element, so at its lattice's period the coarse pattern matches and the grain does not; a copied
patch matches in both. Correlations are computed with FFTs over the chart texels only (the rest
of the atlas is never sampled): ``sum f(x) f(x+s)`` over the texels both in a chart, normalised by
the energy of each side on that overlap.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from scipy import fft as sfft
from scipy.ndimage import gaussian_filter

from houses3k.qc.controls import atlas_layout, chart_mask

#: Shifts shorter than this (m) are left out: neighbouring texels of any texture correlate.
MIN_SHIFT_M = 0.3
#: The longest shift looked at (m): a texture that repeats at a longer period repeats at a
#: multiple of a shorter one within the charts, or covers little of the house.
MAX_SHIFT_M = 4.0
#: The overlap a shift needs, as a share of the chart texels: tiny overlaps correlate by chance.
MIN_OVERLAP = 0.25
#: The blur (texels) whose residual is the fine detail compared.
HIGHPASS_SIGMA_TEXELS = 1.0
#: Rec. 601 luma weights: the grey level SIFT sees.
LUMA = np.array([0.299, 0.587, 0.114])


def texture_repetition(texture: np.ndarray, mask: np.ndarray, texels_per_m: float) -> dict[str, Any]:
    """The repetition figure of an atlas: ``texture`` (H, W, 3) uint8 or (H, W) grey, ``mask``
    (H, W) bool (the chart texels), ``texels_per_m`` its full density. Returns ``repetition``
    (the largest correlation, at most 1: an exact copy) and ``shift_m`` ((dy, dx) in metres of
    the surface at full density, where it was found)."""
    if texture.shape[:2] != mask.shape:
        raise ValueError(f"texture {texture.shape[:2]} and chart mask {mask.shape} differ in size")
    if texels_per_m <= 0:
        raise ValueError(f"texels_per_m must be > 0, got {texels_per_m}")
    grey = texture.astype(np.float64) @ LUMA if texture.ndim == 3 else texture.astype(np.float64)
    m = mask.astype(np.float64)
    n = float(m.sum())
    if n == 0:
        return {"repetition": 0.0, "shift_m": [0.0, 0.0]}
    detail = (grey - gaussian_filter(grey, HIGHPASS_SIGMA_TEXELS)) * m
    detail[mask] -= detail[mask].mean()
    reach = int(np.ceil(MAX_SHIFT_M * texels_per_m))
    H, W = mask.shape
    # zero padding by the longest shift keeps the circular correlation from wrapping round
    shape = (sfft.next_fast_len(H + reach, real=True), sfft.next_fast_len(W + reach, real=True))
    f, f2, mm = (sfft.rfft2(a, shape, workers=-1) for a in (detail, detail * detail, m))

    def corr(a, b):   # sum_x a(x) b(x + s), for every shift s
        return sfft.irfft2(np.conj(a) * b, shape, workers=-1)

    num, e1, e2, overlap = corr(f, f), corr(f2, mm), corr(mm, f2), corr(mm, mm)
    dy = np.fft.fftfreq(shape[0], 1.0 / shape[0])[:, None]
    dx = np.fft.fftfreq(shape[1], 1.0 / shape[1])[None, :]
    dist_m = np.hypot(dy, dx) / texels_per_m
    ok = (dist_m >= MIN_SHIFT_M) & (dist_m <= MAX_SHIFT_M) & (overlap >= MIN_OVERLAP * n)
    energy = np.sqrt(np.maximum(e1 * e2, 0.0))
    ok &= energy > 1e-9 * n
    if not ok.any():
        return {"repetition": 0.0, "shift_m": [0.0, 0.0]}
    ncc = np.where(ok, num / np.where(ok, energy, 1.0), -np.inf)
    k = np.unravel_index(int(np.argmax(ncc)), ncc.shape)
    return {"repetition": float(min(1.0, ncc[k])),
            "shift_m": [round(float(dy[k[0], 0]) / texels_per_m, 3), round(float(dx[0, k[1]]) / texels_per_m, 3)]}


def house_repetition(house) -> dict[str, Any]:
    """:func:`texture_repetition` of a built house's atlas (0 for a house without a texture:
    nothing of it repeats, and the SfM criteria judge it)."""
    if house.texture is None:
        return {"repetition": 0.0, "shift_m": [0.0, 0.0]}
    atlas, tpm = atlas_layout(house)
    return texture_repetition(house.texture, chart_mask(atlas, house.texture.shape[:2]), tpm)
