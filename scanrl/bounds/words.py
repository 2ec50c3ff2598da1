"""Masks of ground-truth points as 64-bit words: what the exact searches take unions of."""
from __future__ import annotations

import numpy as np
from numba import njit


def pack(masks: np.ndarray) -> np.ndarray:
    """(n, P) bool -> (n, ceil(P / 64)) uint64, point ``p`` at bit ``p % 64`` of word ``p // 64``."""
    masks = np.asarray(masks, dtype=bool)
    pad = (-masks.shape[1]) % 64
    packed = np.packbits(np.pad(masks, ((0, 0), (0, pad))), axis=1, bitorder="little")
    return np.ascontiguousarray(packed).view(np.uint64)


@njit(inline="always")
def popcount(x):
    """The set bits of a uint64."""
    x = x - ((x >> np.uint64(1)) & np.uint64(0x5555555555555555))
    x = (x & np.uint64(0x3333333333333333)) + ((x >> np.uint64(2)) & np.uint64(0x3333333333333333))
    x = (x + (x >> np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    return int((x * np.uint64(0x0101010101010101)) >> np.uint64(56))


@njit(cache=True)
def top_gains(words, union, eligible, r, gains):
    """The sum of the ``r`` largest gains (points of a row of ``words`` not in ``union``) among the
    rows where ``eligible`` (n,) is true: what ``r`` more views can add at most, coverage being
    submodular. ``gains`` (n,) is scratch space."""
    n, w = words.shape
    m = 0
    for j in range(n):
        if not eligible[j]:
            continue
        g = 0
        for i in range(w):
            g += popcount(words[j, i] & ~union[i])
        gains[m] = g
        m += 1
    total = 0
    for _ in range(min(r, m)):
        best, at = -1, -1
        for j in range(m):
            if gains[j] > best:
                best, at = gains[j], j
        total += best
        gains[at] = -1
    return total
