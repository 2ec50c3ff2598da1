"""Scan targets: a house (built in memory or read from a generated dataset) or any mesh, scaled
into the paper's scene frame with its ground-truth points, ready to render and to score.

Scene frame: the paper's (its houses' 1 unit = 1 Unreal cm, a house 100-200 units across). A
target is scaled uniformly to fit in a sphere of ``radius`` units (default 75) around the origin
with its base at z = 0, so a camera at 100 units or more never enters it; ``scale`` is units per
metre of the source mesh, so a unit's length depends on the target.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

from groundwork.seeding import rng_for
from houses3k import build_house
from houses3k.export.obj import read_obj
from houses3k.export.ply import read_ply
from houses3k.mesh.groundtruth import ground_truth_points, sample_surface
from houses3k.model.ids import HouseId, parse_house_id
from houses3k.render.scene import Scene
from houses3k.shapes.shape import ShapeError, build_shape, parse_target
from scanrl.config import EnvConfig
from scanrl.recon.coverage import CoverageProbe
from scanrl.recon.tsdf import TSDFConfig


@dataclass
class Target:
    """``name``; ``vertices`` (V, 3) and ``gt_points`` (P, 3) in scene units; ``scale``."""

    name: str
    scene: Scene
    vertices: np.ndarray
    faces: np.ndarray
    gt_points: np.ndarray
    scale: float
    probe: CoverageProbe

    @property
    def height(self) -> float:
        return float(self.vertices[:, 2].max())

    @property
    def middle_height(self) -> float:
        """The middle of the target's height (scene units): what planned views aim at and the
        seen map is drawn around."""
        z = self.vertices[:, 2]
        return float((z.min() + z.max()) / 2)


def fit_scale(vertices_m: np.ndarray, radius: float) -> float:
    """Units per metre that fit ``vertices_m`` (base at z = 0, footprint centred) in a sphere."""
    return float(radius / np.linalg.norm(vertices_m, axis=1).max())


def make_target(name: str, vertices_m: np.ndarray, faces: np.ndarray, gt_m: np.ndarray, uv=None, texture=None,
                face_material=None, radius: float = 75.0, tsdf: TSDFConfig | None = None,
                threshold: float = 2.8, ground: bool = True, recentre: bool = False) -> Target:
    tsdf = tsdf or TSDFConfig()
    v = np.asarray(vertices_m, dtype=np.float64)
    gt = np.asarray(gt_m, dtype=np.float64)
    if recentre:   # arbitrary meshes: footprint on the origin, base on the ground
        lo, hi = v.min(0), v.max(0)
        shift = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
        v, gt = v - shift, gt - shift
    scale = fit_scale(v, radius)
    vs, gts = v * scale, gt * scale
    scene = Scene(vs, faces, uv, texture, face_material, ground_size=radius * 8 if ground else 0.0)
    return Target(name=name, scene=scene, vertices=vs, faces=np.asarray(faces), gt_points=gts, scale=scale,
                  probe=CoverageProbe(gts, tsdf, threshold))


def dataset_house_files(house_id: str | HouseId, data_dir: str | Path) -> tuple[Path, Path]:
    """(OBJ, ground-truth PLY) of ``house_id`` in the generated dataset ``data_dir``; a
    FileNotFoundError says which is missing (the dataset, or the house in it)."""
    hid = house_id if isinstance(house_id, HouseId) else parse_house_id(house_id)
    root = Path(data_dir)
    if not root.is_dir():
        raise FileNotFoundError(f"dataset path {root} does not exist (generate one with `houses3k generate --out "
                                f"{root}`)")
    folder = root / hid.relative_dir()
    obj, ply = folder / f"{hid}.obj", folder / f"{hid}_gt.ply"
    for p in (obj, ply):
        if not p.exists():
            raise FileNotFoundError(f"{p}: missing from the dataset (is {hid} generated?)")
    return obj, ply


def house_target(house_id: str, seed: int = 0, data_dir: str | Path | None = None,
                 texels_per_m: float | None = None, **kw) -> Target:
    """The target for a Houses3K house: from ``data_dir`` (a generated dataset) if given, else
    built in memory by :func:`houses3k.build_house`; its texture at ``texels_per_m`` (default:
    the dataset's), a dataset's reduced by the nearest whole factor. Raises ``ValueError``
    naming a bad id and ``FileNotFoundError`` naming a missing dataset path or file."""
    hid = parse_house_id(house_id)
    if data_dir is None:
        house = build_house(hid, seed=seed, texels_per_m=texels_per_m)
        g = house.geometry
        pts, _ = ground_truth_points(g, seed)
        return make_target(str(hid), g.vertices, g.faces, pts, house.uv, house.texture, g.face_material, **kw)

    obj, ply = dataset_house_files(hid, data_dir)
    folder = obj.parent
    verts, faces, uv, texture, mats = read_obj(obj)
    if texture is not None and texels_per_m:
        try:
            have = float(json.loads((folder / "meta.json").read_text())["texture"]["texels_per_m"])
        except (OSError, ValueError, KeyError, TypeError):
            have = texels_per_m
        factor = max(1, round(have / texels_per_m))
        if factor > 1:
            texture = np.asarray(Image.fromarray(texture).reduce(factor))
    pts, _ = read_ply(ply)
    return make_target(str(hid), verts, faces, pts, uv, texture, mats, **kw)


def env_settings(cfg: EnvConfig) -> dict:
    """:func:`make_target`'s arguments that an env's settings fix: its scene radius, grid,
    coverage threshold and ground."""
    return dict(radius=cfg.scene_radius, tsdf=cfg.tsdf, threshold=cfg.coverage_threshold, ground=cfg.ground)


def env_house_target(house_id: str, cfg: EnvConfig, data_dir: str | Path | None = None) -> Target:
    """:func:`house_target` with an env's settings: its seed, texture density and
    :func:`env_settings`."""
    return house_target(house_id, seed=cfg.seed, data_dir=data_dir, texels_per_m=cfg.texels_per_m,
                        **env_settings(cfg))


def shape_target(shape_id: str, texels_per_m: float | None = None, **kw) -> Target:
    """The target for a shape of :mod:`houses3k.shapes`, built in memory with its ground-truth
    points: ``SHAPE_S<seed>_<index>`` untextured (plain shaded), ``..._SET<A-E>`` painted with that
    texture set at ``texels_per_m`` (default: the houses' dataset density); ``kw`` as :func:`make_target`."""
    sid, texture_set = parse_target(shape_id)
    s = build_shape(sid)
    if texture_set is None:
        return make_target(shape_id, s.vertices, s.faces, s.points, **kw)
    from houses3k.shapes.texture import texture_shape

    uv, texture, material = texture_shape(s, texture_set, texels_per_m)
    return make_target(shape_id, s.vertices, s.faces, s.points, uv, texture, material, **kw)


#: A target id of the env (``ScanEnv(houses=...)``): a house (``BAT1_SETA_HOUSE1``), a shape of
#: houses3k.shapes (``SHAPE_S0_0007``; painted with a texture set: ``SHAPE_S0_0007_SETB``) or the
#: bundled Stanford Bunny (``stanford_bunny``).
BUNNY_ID = "stanford_bunny"
TARGET_ID_FORMS = ("a house (BAT<b>_SET<s>_HOUSE<n>), a shape (SHAPE_S<seed>_<index>, textured ..._SET<A-E>) or "
                   "stanford_bunny")


def target_kind(name: str) -> str:
    """``"house"``, ``"shape"`` or ``"mesh"`` (the bunny) for a target id; a ValueError names an
    id of none of these forms."""
    if name == BUNNY_ID:
        return "mesh"
    if name.startswith("SHAPE_"):
        try:
            parse_target(name)
        except ShapeError as exc:
            raise ValueError(f"{exc}; a target is {TARGET_ID_FORMS}") from None
        return "shape"
    try:
        parse_house_id(name)
    except ValueError as exc:
        raise ValueError(f"{exc}; a target is {TARGET_ID_FORMS}") from None
    return "house"


def env_target(name: str, cfg: EnvConfig, data_dir: str | Path | None = None) -> Target:
    """The target of id ``name`` (:func:`target_kind`) with an env's settings; a house as
    :func:`env_house_target` (``data_dir`` applies to houses only)."""
    kind = target_kind(name)
    if kind == "house":
        return env_house_target(name, cfg, data_dir)
    if kind == "shape":
        return shape_target(name, texels_per_m=cfg.texels_per_m, **env_settings(cfg))
    return mesh_target(BUNNY_PATH, seed=cfg.seed, **env_settings(cfg))


def mesh_target(path: str | Path, n_points: int = 10_000, seed: int = 0, **kw) -> Target:
    """A target from any mesh file trimesh reads (e.g. the Stanford Bunny), untextured, with
    ``n_points`` ground-truth points sampled uniformly by area."""

    mesh = trimesh.load(str(path), force="mesh", process=True)
    v = np.asarray(mesh.vertices, dtype=np.float64)
    lo, hi = v.min(0), v.max(0)
    v = v - np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    f = np.asarray(mesh.faces)
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    areas = 0.5 * np.linalg.norm(n, axis=1)
    normals = n / np.maximum(2 * areas[:, None], 1e-30)
    pts, _, _ = sample_surface(v, f, normals, areas, n_points, rng_for(seed, "mesh-gt", Path(path).name))
    return make_target(Path(path).stem, v, f, pts, **kw)


#: The Stanford Bunny (public domain, Stanford 3D Scanning Repository), shipped with the project.
#: The Stanford Bunny the package ships (``scanrl/meshes``: in a checkout a link to
#: ``assets/targets``).
BUNNY_PATH = Path(str(resources.files("scanrl") / "meshes" / "stanford_bunny.ply")).resolve()
