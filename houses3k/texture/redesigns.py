"""Which texture a house gets: the texture QC's redesigns, resolved in one place.

A house's texture is set by three numbers: ``detail`` (scales the pattern's variation),
``variant`` (re-seeds its paints and noise) and ``contrast`` (heavier wear: dirt, patches,
element-to-element tone, and a lift of the darkest tones). The defaults are 1, 0 and 0. The texture QC (``houses3k qc``)
raises them for a (batch, set) that structure-from-motion cannot reconstruct, and records what
it chose in two places:

* ``OUT/texture_overrides.json``, per house, for the dataset in ``OUT`` (written by a QC run);
* ``assets/modules/texture_redesigns.toml``, per (seed, batch, set): the redesigns adopted into
  the release, so that a fresh ``houses3k generate`` and a house built in memory (the Scan-RL
  environment's) already carry the textures that passed.

The first wins over the second; both win over the defaults.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from houses3k.model.ids import HouseId
from houses3k.model.vocabulary import Vocabulary


@dataclass(frozen=True)
class TextureParams:
    """Texture settings of one house."""

    detail: float = 1.0
    variant: int = 0
    contrast: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def texture_entry(hid: HouseId, seed: int, vocab: Vocabulary,
                  overrides: dict[str, dict[str, Any]] | None = None) -> dict[str, Any]:
    """The record that sets house ``hid``'s texture in the dataset of ``seed``: the dataset's
    own ``overrides`` entry (keyed by house id), else the adopted redesign of its (batch, set),
    else an empty dict (the defaults). Besides the settings it may carry ``tries``."""
    return (overrides or {}).get(str(hid)) or vocab.redesigns.get((seed, hid.batch, hid.set)) or {}


def texture_params(hid: HouseId, seed: int, vocab: Vocabulary,
                   overrides: dict[str, dict[str, Any]] | None = None) -> TextureParams:
    """The texture settings of house ``hid`` in the dataset of ``seed`` (see :func:`texture_entry`)."""
    entry = texture_entry(hid, seed, vocab, overrides)
    if not entry:
        return TextureParams()
    return TextureParams(detail=float(entry.get("detail", 1.0)), variant=int(entry.get("variant", 0)),
                         contrast=float(entry.get("contrast", 0.0)))
