"""Seeds derived by hashing, so no code path ever touches global random state.

Every random choice in the generator draws from a ``numpy.random.Generator`` seeded by
:func:`derive_seed` from the dataset seed and a key naming what is being made (a house id,
a geometry, a texture). The same key gives the same stream on every run and every machine,
whatever order or process the work runs in.
"""
from __future__ import annotations

import hashlib

import numpy as np


def derive_seed(*parts: object) -> int:
    """Return a 63-bit integer seed from the ``repr``-free string form of ``parts``."""
    text = "\x1f".join(str(p) for p in parts).encode("utf-8")
    return int.from_bytes(hashlib.blake2b(text, digest_size=8).digest(), "little") >> 1


def rng_for(*parts: object) -> np.random.Generator:
    """A fresh PCG64 generator seeded from ``parts`` (see :func:`derive_seed`)."""
    return np.random.Generator(np.random.PCG64(derive_seed(*parts)))
