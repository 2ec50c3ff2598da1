"""Houses3K: procedural, watertight, textured 3D house models.

The public entry point is :func:`build_house`, which builds one house in memory;
:mod:`houses3k.dataset` writes the dataset to disk and :class:`Dataset` reads it back. The
builders are imported on first use, so that a light module of the package (the ids, the command
runner) loads without the generator.
"""
from groundwork.version import __version__
from houses3k.model.ids import HouseId, parse_house_id
from houses3k.version import GENERATOR_VERSION

__all__ = ["GENERATOR_VERSION", "__version__", "HouseId", "parse_house_id", "House",
           "build_house", "build_geometry", "Dataset"]

_LAZY = {"build_house": "houses3k.builder", "build_geometry": "houses3k.builder", "House": "houses3k.model.house",
         "Dataset": "houses3k.reader"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
