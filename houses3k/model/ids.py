"""House ids (``BAT{b}_SET{S}_HOUSE{n}``), the dataset layout and range arguments."""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

N_BATCHES = 12
SETS = "ABCDE"
N_HOUSES = 50
#: The house of the paper's single-house experiments (Tables 1 and 2): what a command or an env
#: scans when no house is named.
DEFAULT_HOUSE = "BAT6_SETA_HOUSE44"
#: Batch numbers, 1..N_BATCHES, and the range argument that names them all.
BATCHES = tuple(range(1, N_BATCHES + 1))
ALL_BATCHES = f"1-{N_BATCHES}"

_ID_RE = re.compile(r"^BAT(\d{1,2})_SET([A-Z])_HOUSE(\d{1,2})$")
_SET_RE = re.compile(r"^BAT(\d{1,2})_SET([A-Z])$")


@dataclass(frozen=True, order=True)
class HouseId:
    """One house: batch 1-12, texture set A-E, geometry number 1-50."""

    batch: int
    set: str
    number: int

    def __post_init__(self) -> None:
        if not 1 <= self.batch <= N_BATCHES:
            raise ValueError(f"batch must be 1..{N_BATCHES}, got {self.batch}")
        if self.set not in SETS or len(self.set) != 1:
            raise ValueError(f"set must be one of {', '.join(SETS)}, got {self.set!r}")
        if not 1 <= self.number <= N_HOUSES:
            raise ValueError(f"house number must be 1..{N_HOUSES}, got {self.number}")

    def __str__(self) -> str:
        return f"BAT{self.batch}_SET{self.set}_HOUSE{self.number}"

    @property
    def set_index(self) -> int:
        """0 for set A ... 4 for set E."""
        return SETS.index(self.set)

    @property
    def geometry_key(self) -> str:
        """Names the geometry shared by the 5 texture sets, e.g. ``BAT6_HOUSE44``."""
        return geometry_key(self.batch, self.number)

    @property
    def set_key(self) -> str:
        """Names this house's batch and texture set, e.g. ``BAT6_SETA``."""
        return set_key(self.batch, self.set)

    def relative_dir(self) -> Path:
        """Folder of this house inside a dataset: ``BATCH_{b}/Set_{S}/{id}``."""
        return Path(f"BATCH_{self.batch}") / f"Set_{self.set}" / str(self)


def parse_house_id(text: str) -> HouseId:
    """Parse ``BAT6_SETA_HOUSE44``; raises ``ValueError`` naming the expected form."""
    m = _ID_RE.match(text.strip())
    if not m:
        raise ValueError(f"not a house id: {text!r} (expected BAT{{1-12}}_SET{{A-E}}_HOUSE{{1-50}}, "
                         f"e.g. BAT6_SETA_HOUSE44)")
    return HouseId(int(m.group(1)), m.group(2), int(m.group(3)))


def house_dir(root: str | Path, house_id: str | HouseId) -> Path:
    """The folder of house ``house_id`` in the dataset at ``root``."""
    hid = house_id if isinstance(house_id, HouseId) else parse_house_id(house_id)
    return Path(root) / hid.relative_dir()


def parse_int_range(text: str, lo: int, hi: int, what: str) -> list[int]:
    """Parse ``"1-12"``, ``"3"`` or ``"1,4,7-9"`` into sorted unique ints within [lo, hi]."""
    out: set[int] = set()
    for part in str(text).split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if not m:
            raise ValueError(f"{what}: cannot read {part!r} in {text!r} (use forms like 3, 1-12 or 1,4,7-9)")
        a = int(m.group(1))
        b = int(m.group(2) or a)
        if a > b:
            raise ValueError(f"{what}: {part!r} is reversed (write {b}-{a})")
        if a < lo or b > hi:
            raise ValueError(f"{what}: {part!r} is outside {lo}-{hi}")
        out.update(range(a, b + 1))
    return sorted(out)


def parse_set_range(text: str) -> list[str]:
    """Parse ``"A-E"``, ``"B"`` or ``"A,C-D"`` into sorted unique set letters."""
    out: set[str] = set()
    for part in str(text).upper().split(","):
        part = part.strip()
        m = re.fullmatch(r"([A-Z])(?:-([A-Z]))?", part)
        if not m:
            raise ValueError(f"sets: cannot read {part!r} in {text!r} (use forms like A, A-E or A,C)")
        a, b = m.group(1), m.group(2) or m.group(1)
        if a not in SETS or b not in SETS or a > b:
            raise ValueError(f"sets: {part!r} is outside A-E")
        out.update(SETS[SETS.index(a): SETS.index(b) + 1])
    return sorted(out)


def geometry_key(batch: int, number: int) -> str:
    """The name of the geometry shared by a batch's 5 sets of house ``number``: ``BAT6_HOUSE44``."""
    return f"BAT{batch}_HOUSE{number}"


def set_key(batch: int, set_: str) -> str:
    """The name of one texture set of a batch: ``BAT9_SETB``."""
    HouseId(batch, set_, 1)   # the same checks as a house id's
    return f"BAT{batch}_SET{set_}"


def parse_set_key(text: str) -> tuple[int, str]:
    """Parse ``BAT9_SETB`` into (9, "B"); raises ``ValueError`` naming the expected form."""
    m = _SET_RE.match(text.strip())
    if not m:
        raise ValueError(f"not a batch and texture set: {text!r} (expected BAT{{1-12}}_SET{{A-E}}, e.g. BAT9_SETB)")
    batch, set_ = int(m.group(1)), m.group(2)
    HouseId(batch, set_, 1)
    return batch, set_
