"""The exporters of a house's folder, looked up by name (as trimesh looks up its exporters).

An :class:`Exporter` writes one kind of file for one house into its folder and returns the paths
it wrote. ``houses3k generate --formats`` chooses among the :func:`formats` (the exporters that
are optional); the others are written for every house. :func:`run_exporters` runs the chosen
ones in the registry's order, which is the order the files of a house are written in.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from groundwork.atomic import write_bytes
from houses3k.export.obj import texture_name, write_obj
from houses3k.export.ply import write_ply
from houses3k.export.usd import write_usd
from houses3k.mesh.watertight import verify_obj
from houses3k.model.house import House


@dataclass
class ExportJob:
    """One house being written: the house, its folder and file stem, its atlas encoded once,
    its ground-truth points and normals ((N, 3) m each), whether the OBJ is read back and
    checked, and the paths written so far."""

    house: House
    folder: Path
    stem: str
    texture: bytes
    gt: tuple[np.ndarray, np.ndarray]
    reload_check: bool = True
    written: list[Path] = field(default_factory=list)

    def texture_file(self) -> Path:
        """The atlas image beside the meshes, written once for the formats that name it."""
        path = self.folder / texture_name(self.stem)
        if path not in self.written:
            write_bytes(path, self.texture)
            self.written.append(path)
        return path


@dataclass(frozen=True)
class Exporter:
    """``name``: the format's name (``--formats``); ``write``: writes the job's files and returns
    them; ``optional``: chosen by ``--formats`` (else written for every house); ``what``: one line
    for help texts and the docs."""

    name: str
    write: Callable[[ExportJob], list[Path]]
    optional: bool
    what: str


def _obj(job: ExportJob) -> list[Path]:
    paths = write_obj(job.house, job.folder, job.stem, job.texture)
    job.written.append(paths[-1])   # the atlas: a USD beside it names the same file
    if job.reload_check:
        verify_obj(job.folder / f"{job.stem}.obj", expect_faces=len(job.house.geometry.faces))
    return paths[:-1]


def _usd(job: ExportJob) -> list[Path]:
    job.texture_file()
    return [write_usd(job.house, job.folder, job.stem)]


def _ground_truth_ply(job: ExportJob) -> list[Path]:
    pts, nrm = job.gt
    return [write_ply(job.folder / f"{job.stem}_gt.ply", pts, nrm,
                      f"Houses3K {job.stem} ground truth, {len(pts)} points, metres")]


EXPORTERS: dict[str, Exporter] = {}


def register_exporter(exporter: Exporter) -> Exporter:
    if exporter.name in EXPORTERS:
        raise ValueError(f"an exporter named {exporter.name!r} is registered already")
    EXPORTERS[exporter.name] = exporter
    return exporter


register_exporter(Exporter("obj", _obj, True, "mesh as OBJ + MTL with the texture atlas (JPEG), read back and "
                                              "checked watertight"))
register_exporter(Exporter("usd", _usd, True, "mesh as USD (UsdGeom.Mesh with a UsdPreviewSurface) naming the atlas"))
register_exporter(Exporter("ply", _ground_truth_ply, False, "ground-truth surface points and normals as binary PLY "
                                                            "(every house)"))


def formats() -> tuple[str, ...]:
    """The formats ``--formats`` chooses among."""
    return tuple(name for name, e in EXPORTERS.items() if e.optional)


def check_formats(chosen: tuple[str, ...]) -> tuple[str, ...]:
    """``chosen`` if every name is a format; a ValueError naming the unknown ones otherwise."""
    bad = [f for f in chosen if f not in formats()]
    if bad or not chosen:
        raise ValueError(f"formats: unknown {', '.join(bad) or '(none given)'}; choose from {', '.join(formats())}")
    return chosen


def run_exporters(job: ExportJob, chosen: tuple[str, ...]) -> list[Path]:
    """Run the ``chosen`` formats' exporters and every non-optional one, in the registry's
    order; returns every path written."""
    check_formats(chosen)
    for exporter in EXPORTERS.values():
        if exporter.optional and exporter.name not in chosen:
            continue
        job.written += exporter.write(job)
    return job.written
