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
