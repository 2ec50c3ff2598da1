"""Rendering: the pinhole camera and orbit poses, the scene (Embree rays or the rasteriser), the
shading kernels.
"""
