"""Materials in a fixed order: a triangle's material index points into :data:`MATERIALS`.
"""
from __future__ import annotations

#: Materials in a fixed order: a triangle's material index points into this tuple.
MATERIALS = ("wall", "wall_alt", "roof", "trim", "frame", "sill", "shutter", "glass", "door",
             "garage_door", "plinth", "chimney", "floor", "column", "railing")
