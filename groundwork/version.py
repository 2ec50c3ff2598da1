"""The package's version: one distribution installs ``houses3k``, ``scanrl``, ``benchmark`` and
this floor, so one number names them all. The generator's version is :mod:`houses3k.version`'s,
the benchmark protocol's :mod:`benchmark.protocol`'s.
"""
__version__ = "0.1.0"
