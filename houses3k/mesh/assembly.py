"""The tagged assembly that unions a house's parts into one solid: body parts, cuts and inserts,
each traced back to its material through manifold3d's original ids.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import manifold3d as m3d

from houses3k.mesh.solids import Manifold


@dataclass
class Assembly:
    """Collects tagged parts in three layers and unions them into one solid.

    ``body`` parts are unioned; ``cuts`` (window and door recesses) are subtracted from the
    body; ``inserts`` (frames, panes, leaves) are then unioned into the recesses. Each part is
    registered with :meth:`Manifold.as_original`, so every triangle of the result can be traced
    back to its part's material through the mesh's run original ids.
    """

    body: list[Manifold] = field(default_factory=list)
    cuts: list[Manifold] = field(default_factory=list)
    inserts: list[Manifold] = field(default_factory=list)
    materials: dict[int, str] = field(default_factory=dict)

    def _tag(self, solid: Manifold, material: str) -> Manifold:
        tagged = solid.as_original()
        self.materials[tagged.original_id()] = material
        return tagged

    def add(self, solid: Manifold, material: str) -> None:
        self.body.append(self._tag(solid, material))

    def cut(self, solid: Manifold, material: str) -> None:
        """Subtract ``solid``; the faces it leaves behind get ``material``."""
        self.cuts.append(self._tag(solid, material))

    def insert(self, solid: Manifold, material: str) -> None:
        self.inserts.append(self._tag(solid, material))

    def solid(self) -> Manifold:
        result = Manifold.batch_boolean(self.body, m3d.OpType.Add)
        if self.cuts:
            result = result - Manifold.batch_boolean(self.cuts, m3d.OpType.Add)
        if self.inserts:
            result = Manifold.batch_boolean([result] + self.inserts, m3d.OpType.Add)
        return result
