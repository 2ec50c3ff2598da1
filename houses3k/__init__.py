"""Houses3K: procedural, watertight, textured 3D house models.

The public entry point is :func:`build_house`, which builds one house in memory;
:mod:`houses3k.dataset` writes the dataset to disk.
"""
from houses3k.core.version import GENERATOR_VERSION, __version__
from houses3k.house import build_geometry, build_house
from houses3k.model.house import House
from houses3k.model.ids import HouseId, parse_house_id

__all__ = ["GENERATOR_VERSION", "__version__", "HouseId", "parse_house_id", "House",
           "build_house", "build_geometry"]
