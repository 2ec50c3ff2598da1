"""Solid geometry: manifold3d primitives and wall frames, the tagged assembly, the watertight and
one-shell checks, and ground-truth points.
"""
