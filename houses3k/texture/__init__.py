"""Textures: the UV atlas, the material patterns, paints, and the QC's redesigns.
"""
