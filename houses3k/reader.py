"""Reading a generated dataset: :class:`Dataset` checks its manifest and hands out houses by
id or index, each loaded when first touched, so that it drops into a data loader (torch's
``DataLoader`` takes it as it is: ``len`` and indexing) without the package importing torch."""
from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from groundwork.atomic import sha256_file
from groundwork.problems import PathProblem
from houses3k.export.house_files import dumps
from houses3k.model.ids import HouseId, house_dir, parse_house_id


class DatasetError(PathProblem):
    """A dataset folder that cannot be read: its path and what is wrong."""


@dataclass
class HouseRecord:
    """One house of a :class:`Dataset`. ``mesh`` (a textured ``trimesh.Trimesh``, metres, z up:
    its vertices split along the UV seams, as a textured mesh's are), ``solid`` (the same
    surface welded: one watertight body, no texture, read without the atlas), ``points`` and
    ``normals`` (the ground truth, (N, 3) float64) and ``meta`` (its ``meta.json``) are read on
    first access."""

    id: HouseId
    folder: Path

    @cached_property
    def meta(self) -> dict[str, Any]:
        return json.loads((self.folder / "meta.json").read_text())

    @cached_property
    def mesh(self):
        """The textured surface as one ``trimesh.Trimesh``: a vertex per (position, UV) corner
        pair of the OBJ, so its vertices split along the UV seams, and the house's one atlas read
        once (trimesh's own OBJ loader repacks the 11 materials' shared atlas into one image
        several times its size)."""
        import trimesh
        from PIL import Image

        obj = self._obj
        positions, uvs = obj["v"], obj["vt"]
        if not len(uvs):
            raise DatasetError(self.folder / f"{self.id}.obj", "no texture coordinates")
        pairs, corners = np.unique(obj["f"] * len(uvs) + obj["ft"], return_inverse=True)
        atlas = self.folder / self._atlas_name()
        try:
            with Image.open(atlas) as im:
                image = im.convert("RGB")
        except FileNotFoundError:
            raise DatasetError(atlas, "missing: the texture the OBJ's materials name") from None
        visual = trimesh.visual.TextureVisuals(uv=uvs[pairs % len(uvs)], image=image)
        return trimesh.Trimesh(positions[pairs // len(uvs)], corners.reshape(-1, 3), visual=visual, process=False)

    def _atlas_name(self) -> str:
        mtl = self.folder / f"{self.id}.mtl"
        try:
            names = {ln.split(maxsplit=1)[1].strip() for ln in mtl.read_text().splitlines() if ln.startswith("map_Kd")}
        except FileNotFoundError:
            raise DatasetError(mtl, "missing: the OBJ's materials") from None
        if len(names) != 1:
            raise DatasetError(mtl, f"expected one texture for every material, found {len(names)}")
        return names.pop()

    @cached_property
    def _obj(self) -> dict[str, np.ndarray]:
        """The OBJ's positions ``v`` (V, 3), UVs ``vt`` (T, 2), and per face the position and UV
        indices ``f``, ``ft`` (F, 3), 0-based."""
        obj = self.folder / f"{self.id}.obj"
        try:
            lines = obj.read_text().splitlines()
        except FileNotFoundError:
            raise DatasetError(obj, "missing (the dataset was generated without the obj format?)") from None
        v = np.array([ln.split()[1:4] for ln in lines if ln.startswith("v ")], dtype=np.float64).reshape(-1, 3)
        vt = np.array([ln.split()[1:3] for ln in lines if ln.startswith("vt ")], dtype=np.float64).reshape(-1, 2)
        corners = [[c.split("/") for c in ln.split()[1:4]] for ln in lines if ln.startswith("f ")]
        f = np.array([[c[0] for c in face] for face in corners], dtype=np.int64).reshape(-1, 3) - 1
        ft = (np.array([[c[1] for c in face] for face in corners], dtype=np.int64).reshape(-1, 3) - 1
              if corners and len(corners[0][0]) > 1 else np.zeros((0, 3), np.int64))
        if not len(v) or not len(f) or f.min() < 0 or f.max() >= len(v):
            raise DatasetError(obj, f"not a triangle mesh of its vertices ({len(v)} vertices, {len(f)} faces)")
        return {"v": v, "vt": vt, "f": f, "ft": ft}

    @cached_property
    def solid(self):
        """The house as one welded, watertight ``trimesh.Trimesh`` (metres, z up): the OBJ's
        vertex positions, which the generator writes once each, and its faces; no texture is
        read, so it is light."""
        import trimesh

        return trimesh.Trimesh(self._obj["v"], self._obj["f"], process=False)

    @cached_property
    def _ground_truth(self) -> tuple[np.ndarray, np.ndarray]:
        from houses3k.export.ply import read_ply

        return read_ply(self.folder / f"{self.id}_gt.ply")

    @property
    def points(self) -> np.ndarray:
        return self._ground_truth[0]

    @property
    def normals(self) -> np.ndarray:
        return self._ground_truth[1]


class Dataset:
    """A dataset written by ``houses3k generate --out DIR``.

    ``Dataset(DIR)`` reads ``DIR/manifest.json`` and checks that every house it lists is there
    (with ``verify=True``, that every file's sha256 matches too); ``ds["BAT6_SETA_HOUSE44"]`` or
    ``ds[i]`` is a :class:`HouseRecord`; :meth:`houses` lists ids by batch, set, or among a
    collection of ids (a split's: ``load_split("geometry", 6).test``, from :mod:`benchmark.splits`).
    """

    def __init__(self, root: str | Path, verify: bool = False):
        self.root = Path(root)
        path = self.root / "manifest.json"
        if not self.root.is_dir():
            raise DatasetError(self.root, "no such dataset folder (generate one with `houses3k generate --out DIR`)")
        try:
            self.manifest = json.loads(path.read_text())
        except FileNotFoundError:
            raise DatasetError(path, "missing: not a finished dataset (`houses3k generate` again resumes it)") \
                from None
        except json.JSONDecodeError as exc:
            raise DatasetError(path, f"not valid JSON ({exc})") from None
        files = self.manifest.get("files")
        if not isinstance(files, list) or "dataset_hash" not in self.manifest:
            raise DatasetError(path, "not a Houses3K manifest (no files or dataset_hash)")
        import hashlib

        if hashlib.sha256(dumps(files).encode()).hexdigest() != self.manifest["dataset_hash"]:
            raise DatasetError(path, "its file list does not match its dataset_hash (edited by hand?)")
        ids = set()
        for f in files:
            p = self.root / f["path"]
            if not p.exists():
                raise DatasetError(p, "listed in the manifest but missing")
            if verify and sha256_file(p) != f["sha256"]:
                raise DatasetError(p, "its sha256 differs from the manifest's")
            if p.name == "meta.json":
                ids.add(parse_house_id(p.parent.name))
        self._ids = sorted(ids)
        self._index = {str(h): h for h in self._ids}

    @property
    def dataset_hash(self) -> str:
        return self.manifest["dataset_hash"]

    @property
    def generator_version(self) -> str:
        return self.manifest["generator_version"]

    def __len__(self) -> int:
        return len(self._ids)

    def __contains__(self, house_id: object) -> bool:
        return str(house_id) in self._index

    def __iter__(self):
        return (self[i] for i in range(len(self)))

    def __getitem__(self, key: int | str | HouseId) -> HouseRecord:
        if isinstance(key, (int, np.integer)):
            hid = self._ids[int(key)]   # IndexError past the end, as a sequence gives
        else:
            hid = self._index.get(str(key))
            if hid is None:
                parse_house_id(str(key))   # a malformed id says so
                raise KeyError(f"{key} is not in the dataset at {self.root} ({len(self)} houses)")
        return HouseRecord(hid, house_dir(self.root, hid))

    def houses(self, batch: int | None = None, set: str | None = None,   # noqa: A002 - the dataset's word
               among: Iterable[str] | None = None) -> list[str]:
        """The ids of the houses of ``batch`` and texture ``set`` (either or both), or among
        ``among``, sorted."""
        keep = None if among is None else {str(h) for h in among}
        return [str(h) for h in self._ids if (batch is None or h.batch == batch) and (set is None or h.set == set)
                and (keep is None or str(h) in keep)]

    def __repr__(self) -> str:
        return f"Dataset({str(self.root)!r}: {len(self)} houses, generator {self.generator_version})"
