"""Houses3K: procedural, watertight, textured 3D house models.

The public entry point is :func:`build_house`, which builds one house in memory;
:mod:`houses3k.generate` writes the dataset to disk.
"""
from houses3k.version import GENERATOR_VERSION, __version__
from houses3k.naming import HouseId, parse_house_id
from houses3k.house import House, build_house, build_geometry

__all__ = ["GENERATOR_VERSION", "__version__", "HouseId", "parse_house_id", "House",
           "build_house", "build_geometry"]
