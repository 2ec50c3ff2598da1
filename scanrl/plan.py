"""``scanrl plan``: a camera path for any mesh, in the mesh's own frame and units, in forms that
survey and structure-from-motion tools read.

The mesh is read with trimesh, turned z-up (``up``) and into metres (``units``), and then put into
the env's frame the way a house is: the centre of its footprint at the origin, its base on the
ground, and scaled to fit the scene's sphere (``PlanFrame``). A planner (a policy file, the shipped
generalist by default, a baseline, or the ceiling's exact search) scans it until the coverage goal or
the view limit. Coverage, and the goal, are shares of the reachable surface: the ground-truth points
some pose of the pose set can cover (:mod:`scanrl.visibility`); the share of all of them is
reported beside it. Every view is written back in the mesh's frame:

- ``path.json``: each view's position, its orientation as a quaternion and as look-at + up, the
  intrinsics and the coverage after it; the frame, the units, the planner and its sha256;
- ``cameras.txt``, ``images.txt``, ``points3D.txt``: COLMAP's text model, with the views as posed
  images and the reconstructed surface points as its points;
- ``waypoints.csv``: x, y, z in the mesh's frame and units, yaw and pitch (z-up, yaw from +x towards
  +y) and the distance flown so far;
- ``waypoints_enu.csv``: the flight in a local east-north-up frame in metres, with compass headings
  and gimbal pitch, and with ``origin`` latitudes, longitudes and altitudes; then also
  ``litchi.csv``, the mission for a flight app (:mod:`scanrl.flight`);
- ``coverage.png``, ``path.png``, ``reconstruction.ply``;
- with ``--verify``, ``verify.json`` and ``verify.png``: structure from motion on the planned views
  (:mod:`scanrl.verify`).

The output folder is written beside its target and renamed into place, so it is never half
written.
"""
from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from groundwork.atomic import sha256_file
from groundwork.problems import PathProblem
from groundwork.seeding import rng_for
from houses3k.mesh.groundtruth import sample_surface
from scanrl.config import EnvConfig
from scanrl.poses import Pose

#: Metres per unit of each ``--units``.
UNITS_M = {"m": 1.0, "cm": 0.01, "mm": 0.001, "ft": 0.3048, "in": 0.0254}
#: The mesh's up axis -> the rotation that makes it z-up (right-handed both ways).
UP_TO_Z = {"z": np.eye(3), "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])}
#: The sizes the pose grid plans for, as the radius of the mesh's bounding sphere in metres:
#: from a statue to a block of buildings. Outside them the units are most likely wrong.
MIN_RADIUS_M, MAX_RADIUS_M = 0.2, 500.0
#: A mesh whose smallest extent is under this share of its largest is a sheet, not a solid.
MIN_THICKNESS = 0.01
BASELINES = ("circ27", "infogain", "ceiling")
#: ``--policy shipped``: the shipped generalist.
SHIPPED = "shipped"
#: A user's camera is fused at this width (pixels), its field of view and aspect kept: fusion's
#: cost grows with the pixels, and the coverage threshold is coarser than a drone's pixel.
FUSION_WIDTH = 160


def parse_camera(intrinsics: str | None = None, sensor: str | None = None):
    """The drone's camera from ``--camera W,H,FX,FY,CX,CY`` (pixels) or ``--sensor
    SENSOR_WIDTH_MM,FOCAL_MM,W,H`` (square pixels, the principal point at the centre); None if
    neither. A ValueError says what is wrong."""
    from houses3k.render.camera import Camera

    if intrinsics and sensor:
        raise ValueError("give --camera or --sensor, not both")
    text, want, form = ((intrinsics, 6, "--camera W,H,FX,FY,CX,CY (pixels)") if intrinsics else
                        (sensor, 4, "--sensor SENSOR_WIDTH_MM,FOCAL_MM,W,H") if sensor else (None, 0, ""))
    if text is None:
        return None
    try:
        nums = [float(x) for x in text.split(",")]
    except ValueError:
        nums = []
    if len(nums) != want or not all(np.isfinite(nums)) or min(nums) <= 0:
        raise ValueError(f"{form} wants {want} positive numbers, got {text!r}")
    if intrinsics:
        w, h, fx, fy, cx, cy = nums
    else:
        sw, f, w, h = nums
        fx = fy = f / sw * w
        cx, cy = w / 2.0, h / 2.0
    if w != int(w) or h != int(h) or min(w, h) < 16:
        raise ValueError(f"{form}: the image size must be whole pixels, at least 16, got {w:g} x {h:g}")
    if not (0 < cx < w and 0 < cy < h):
        raise ValueError(f"{form}: the principal point ({cx:g}, {cy:g}) must lie in the {w:g} x {h:g} image")
    if 2 * np.degrees(np.arctan(w / (2 * fx))) > 150:
        raise ValueError(f"{form}: a {2 * np.degrees(np.arctan(w / (2 * fx))):.0f} degree field of view is wider "
                         "than a pinhole model holds (fisheye lenses are not supported)")
    return Camera(int(w), int(h), fx, fy, cx, cy)


def matrix_to_quaternion(r: np.ndarray) -> np.ndarray:
    """A rotation matrix (3, 3) as a unit quaternion (w, x, y, z), w >= 0 (COLMAP's order)."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(np.asarray(r, dtype=np.float64)).as_quat()
    q = np.array([w, x, y, z])
    return -q if w < 0 else q


class PlanError(PathProblem):
    """A mesh, a policy or an output folder that cannot be planned: the path and the problem."""


@dataclass(frozen=True)
class PlanFrame:
    """How the mesh's frame maps to the env's: ``p_scene = scale * (R @ (m_per_unit * p_mesh) - shift)``.
    ``rotation`` (3, 3) turns the mesh z-up; ``shift`` (3,) metres puts the footprint's centre at
    the origin and the base on the ground; ``scale`` is scene units per metre."""

    units: str
    up: str
    rotation: np.ndarray
    shift: np.ndarray
    scale: float

    @property
    def m_per_unit(self) -> float:
        return UNITS_M[self.units]

    def to_metres_z_up(self, p: np.ndarray) -> np.ndarray:
        return (np.asarray(p, dtype=np.float64) * self.m_per_unit) @ self.rotation.T - self.shift

    def scene_to_mesh(self, p: np.ndarray) -> np.ndarray:
        """Points (N, 3) in scene units -> the mesh's frame and units."""
        return ((np.asarray(p, dtype=np.float64) / self.scale + self.shift) @ self.rotation) / self.m_per_unit

    def rotation_to_mesh(self, r: np.ndarray) -> np.ndarray:
        """A rotation in the scene's axes -> the mesh's axes."""
        return self.rotation.T @ r

    def as_dict(self) -> dict[str, Any]:
        return {"units": self.units, "up": self.up, "metres_per_unit": self.m_per_unit,
                "rotation_to_z_up": self.rotation.tolist(), "shift_m": self.shift.tolist(),
                "scene_units_per_metre": self.scale,
                "scene_units_per_mesh_unit": self.scale * self.m_per_unit}


@dataclass
class Plan:
    """A planned path: the views (camera-to-world (4, 4) in the mesh's frame), the coverage after
    each, the planner, and what the output files need."""

    mesh: Path
    planner: str
    planner_sha256: str | None
    frame: PlanFrame
    camera: Any
    poses: list[np.ndarray]
    coverage: list[float]
    goal: float
    reconstruction: np.ndarray
    mesh_vertices: np.ndarray
    mesh_faces: np.ndarray
    #: the env's poses along the path (scene units: azimuth, elevation, distance, aim height)
    scene_path: list[Pose] = field(default_factory=list)
    watertight: bool = True
    #: the share of the ground truth some pose can cover; ``coverage`` and ``goal`` are shares of it
    reachable_share: float = 1.0
    #: the share of all the ground truth covered at the end
    final_coverage_all: float | None = None
    #: the share of the reachable surface at least ``overlap`` views (distinct poses) cover
    overlap: int = 1
    overlap_share: float | None = None
    #: the views of the planner's own path: a policy's or a baseline's is followed by views added
    #: for ``overlap`` (:func:`scanrl.view_selection.top_up`); None: all of them are the planner's
    planner_views: int | None = None
    #: (P, 3) the ground truth coverage is a share of (the reachable surface), in the mesh's frame
    gt_points: np.ndarray | None = None
    #: the coverage threshold, scene units
    coverage_threshold: float = 2.8

    @property
    def solved(self) -> bool:
        return bool(self.coverage) and self.coverage[-1] > self.goal

    @property
    def planner_coverage(self) -> float:
        """The coverage after the planner's own views (before any added for overlap)."""
        return self.coverage[(self.planner_views or len(self.coverage)) - 1]

    @property
    def planner_solved(self) -> bool:
        """Whether the planner's own views passed the goal (:attr:`solved`: the whole plan's)."""
        return bool(self.coverage) and self.planner_coverage > self.goal


def load_mesh(path: str | Path, units: str = "m", up: str = "z"):
    """The mesh at ``path`` (any format trimesh reads), checked: a PlanError names an unreadable or
    empty file, a point cloud, or a mesh too thin, too small or too large at ``units``. Returns
    (trimesh mesh, vertices (V, 3) in metres z-up with the base at z = 0 and the footprint centred,
    the PlanFrame without its scale)."""
    import trimesh

    p = Path(path)
    if units not in UNITS_M:
        raise PlanError(p, f"unknown units {units!r} (known: {', '.join(UNITS_M)})")
    if up not in UP_TO_Z:
        raise PlanError(p, f"unknown up axis {up!r} (known: {', '.join(UP_TO_Z)})")
    if not p.is_file():
        raise PlanError(p, "no such file")
    try:
        loaded = trimesh.load(str(p), process=True)
    except Exception as exc:   # trimesh raises its own and its loaders' errors
        raise PlanError(p, f"not a mesh trimesh can read ({type(exc).__name__}: {exc})") from None
    if isinstance(loaded, trimesh.PointCloud):
        raise PlanError(p, f"a point cloud ({len(loaded.vertices)} points, no faces): plan needs a surface mesh")
    if isinstance(loaded, trimesh.Scene):
        meshes = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh)] if loaded.geometry else []
        loaded = trimesh.util.concatenate(meshes) if meshes else None
    if loaded is None or not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise PlanError(p, "no faces: an empty file or a point cloud, and plan needs a surface mesh")
    rotation = UP_TO_Z[up]
    v = (np.asarray(loaded.vertices, dtype=np.float64) * UNITS_M[units]) @ rotation.T
    lo, hi = v.min(0), v.max(0)
    shift = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    v = v - shift
    extent = hi - lo
    radius = float(np.linalg.norm(v, axis=1).max())
    if extent.min() < MIN_THICKNESS * extent.max():
        raise PlanError(p, f"too thin to scan around: {extent.min():.3g} m against {extent.max():.3g} m "
                           f"(a sheet, not a solid; its extents in metres at --units {units})")
    if not MIN_RADIUS_M <= radius <= MAX_RADIUS_M:
        raise PlanError(p, f"{2 * radius:.3g} m across at --units {units} (twice its farthest point from the centre "
                           f"of its base): the pose grid plans for {2 * MIN_RADIUS_M:g}-{2 * MAX_RADIUS_M:g} m "
                           "(are the units right?)")
    return loaded, v, PlanFrame(units, up, rotation, shift, 1.0)


def _outside_points(v: np.ndarray, faces: np.ndarray, n: int, seed: int) -> np.ndarray:
    """``n`` ground-truth points sampled by area over the faces a camera above the ground can
    see: the faces of the base the mesh stands on (facing down, at its bottom) are left out."""
    tri = v[faces]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    areas = 0.5 * np.linalg.norm(nrm, axis=1)
    normals = nrm / np.maximum(2 * areas[:, None], 1e-30)
    height = max(float(v[:, 2].max()), 1e-9)
    base = (normals[:, 2] < -0.9) & (tri[:, :, 2].max(1) <= 0.01 * height)
    keep = ~base & (areas > 0)
    # seeded by the seed alone: the same mesh in other units or another file name samples the same points
    pts, _, _ = sample_surface(v, faces[keep], normals[keep], areas[keep], n, rng_for(seed, "plan-gt"))
    return pts


def _env_for(mesh_path: Path, v: np.ndarray, faces: np.ndarray, frame: PlanFrame, cfg: EnvConfig, camera=None):
    """(the env scanning the mesh's reachable surface, the frame with its scale, the reachable
    share of the ground truth, a probe of all of it): coverage, and the goal, are shares of the
    points some pose can cover (:mod:`scanrl.visibility`); ``camera``: the one to fuse with
    instead of the env's (its working resolution)."""
    from scanrl.env import ScanEnv
    from scanrl.targets import make_target
    from scanrl.visibility import reachable_points

    gt = _outside_points(v, faces, 10_000, cfg.seed)
    kw = {"radius": cfg.scene_radius, "tsdf": cfg.tsdf, "threshold": cfg.coverage_threshold, "ground": cfg.ground}
    every = make_target(mesh_path.stem, v, faces, gt, **kw)
    reach = reachable_points(every, cfg, camera)
    target = make_target(mesh_path.stem, v, faces, gt[reach], **kw) if not reach.all() else every
    env = ScanEnv(target=target, config=cfg, target_store=None)
    if camera is not None:
        env.use_camera(camera)
    frame = PlanFrame(frame.units, frame.up, frame.rotation, frame.shift, target.scale)
    return env, frame, float(reach.mean()), every.probe


def _policy_actor(policy_path: Path, env):
    from scanrl.agents.policy_file import PolicyFileError, check_compatible, load_policy

    try:
        policy = load_policy(policy_path)
        check_compatible(policy, env)
    except PolicyFileError as exc:
        raise PlanError(policy_path, f"{exc.problem} (plan drives the discrete 6-action env of the shipped "
                                     "policy's card)") from None

    def act(_env, obs):
        return policy.act(obs[None])[0]

    return act


def plan_mesh(mesh: str | Path, policy: str | Path | None = None, baseline: str | None = None, units: str = "m",
              up: str = "z", coverage: float = 0.96, max_views: int = 50, beam: int = 300,
              default_env: bool = False, overlap: int = 3, overlap_goal: float = 0.9, camera=None,
              max_angle_deg: float = 0.0) -> Plan:
    """Plan views of ``mesh``. By default with the mesh itself: views chosen from a dense
    candidate set by coverage and ordered into a short flight (:mod:`scanrl.view_selection`).
    With ``policy`` (an ONNX or SB3 file, or ``"shipped"`` for the shipped generalist: what a
    building nobody has a model of is scanned with) or ``baseline`` (circ27, infogain, or ceiling:
    the exact search for the fewest steps of the discrete env, the beam search ``beam`` wide its
    incumbent). Until ``coverage`` (a share of the reachable surface) or ``max_views`` views; the
    default planner also until ``overlap_goal`` of it is seen by ``overlap`` views (1: coverage
    alone); with overlap > 1, a policy's or a baseline's path is then followed by views added until
    both goals are met (:func:`scanrl.view_selection.top_up`; ``planner_views`` counts the planner's
    own), and every plan reports its ``overlap``-view share. ``camera``: the drone's camera
    (a :class:`houses3k.render.camera.Camera`, see :func:`parse_camera`): views are fused and scored
    with its field of view, at :data:`FUSION_WIDTH` pixels across, and COLMAP's files name it.
    ``max_angle_deg`` > 0: the default planner's tour gets views between any two the centre sees
    further apart (:func:`scanrl.view_selection.densify`), for structure from motion. An
    ONNX policy plans in the env its card names; one without a card only with ``default_env``
    (EnvConfig's defaults), as ``scanrl eval`` asks."""
    from scanrl.agents.policy_file import policy_digest
    from scanrl.baselines import run_episode

    mesh = Path(mesh)
    _check_plan_args(mesh, policy, baseline, coverage, overlap, overlap_goal, max_views)
    loaded, v, frame = load_mesh(mesh, units, up)
    faces = np.asarray(loaded.faces)
    policy_path, base = _policy_env(policy, baseline, default_env)
    # a view is the start view or a step's: max_views views are max_views - 1 steps
    cfg = dataclasses.replace(base, terminal_coverage=coverage, max_steps=max(1, max_views - 1),
                              terminal_coverage_by_batch=())
    cfg.validate()
    fusion = None if camera is None else camera.resized(FUSION_WIDTH, max(8, round(FUSION_WIDTH * camera.height
                                                                                 / camera.width)))
    env, frame, reach, every = _env_for(mesh, v, faces, frame, cfg, fusion)
    if policy_path is not None and baseline is None:
        run_episode(env, _policy_actor(policy_path, env), max_steps=max_views - 1)
        name, sha = policy_path.name, policy_digest(policy_path)
    else:
        name, sha = _run_planner(env, baseline, coverage, max_views, beam, overlap, overlap_goal, max_angle_deg), None
    # the default planner plans for the overlap itself; any other is topped up for it
    topped = (policy_path or baseline) and overlap > 1
    own = _top_up(env, coverage, overlap, overlap_goal, max_views) if topped else None
    poses = [frame_pose(frame, p.camera_to_world()) for p in env.path]
    recon = frame.scene_to_mesh(np.asarray(env.reconstruction_points()).reshape(-1, 3))
    all_surface = float(every.observed(env.grid.surface_mask()).mean())
    shared = _overlap_share(env, overlap)   # fuses views again: after the path's fusion is read
    return Plan(mesh=mesh, planner=name, planner_sha256=sha, frame=frame, camera=camera or env.depth_camera,
                poses=poses, coverage=[float(c) for c in env.coverage_curve], goal=coverage, reconstruction=recon,
                mesh_vertices=np.asarray(loaded.vertices, dtype=np.float64), mesh_faces=faces,
                scene_path=list(env.path), watertight=_watertight(loaded),
                reachable_share=reach, final_coverage_all=all_surface, overlap=overlap, overlap_share=shared,
                planner_views=own, gt_points=frame.scene_to_mesh(env.target.gt_points),
                coverage_threshold=cfg.coverage_threshold)


def _policy_env(policy, baseline: str | None, default_env: bool) -> tuple[Path | None, EnvConfig]:
    """The policy file a plan runs (None for the default planner and the baselines) and the env
    config it plans in: the one its card names, else EnvConfig's defaults (an ONNX without a card
    only with ``default_env``: a PlanError says so)."""
    from scanrl.agents.policy_card import read_card, shipped_policy

    policy_path = None if baseline or policy is None else shipped_policy() if str(policy) == SHIPPED else Path(policy)
    card = read_card(policy_path) if policy_path is not None and policy_path.suffix == ".onnx" else None
    if policy_path is not None and policy_path.suffix == ".onnx" and card is None and not default_env:
        raise PlanError(policy_path, f"no card beside it ({policy_path.with_suffix('.json').name}, written by scanrl "
                                     "export) to say which env it drives: pass --default-env to plan in the default "
                                     "env")
    return policy_path, EnvConfig.from_dict(card["env"], f"{policy_path} card env") if card else EnvConfig()


def _watertight(loaded) -> bool:
    """Whether the mesh is closed once its vertices are welded by position: a textured mesh's UV
    seams split vertices that the surface shares (a Houses3K OBJ, say)."""
    import trimesh

    if loaded.is_watertight:
        return True
    return bool(trimesh.Trimesh(np.asarray(loaded.vertices), np.asarray(loaded.faces), process=True).is_watertight)


def _check_plan_args(mesh: Path, policy, baseline, coverage: float, overlap: int, overlap_goal: float,
                     max_views: int) -> None:
    """A PlanError for a planner or a goal :func:`plan_mesh` cannot take."""
    if policy is not None and baseline is not None:
        raise PlanError(mesh, "give --policy or --baseline, not both")
    if baseline is not None and baseline not in BASELINES:
        raise PlanError(mesh, f"unknown baseline {baseline!r} (known: {', '.join(BASELINES)})")
    if not 0 < coverage <= 1:
        raise PlanError(mesh, f"--coverage must be in (0, 1], got {coverage}")
    if overlap < 1 or not 0 <= overlap_goal <= 1:
        raise PlanError(mesh, f"--overlap must be >= 1 and --overlap-goal in [0, 1], got {overlap}, {overlap_goal}")
    if max_views < 1:
        raise PlanError(mesh, f"--max-views must be >= 1, got {max_views}")


def _overlap_share(env, k: int) -> float:
    """The share of the reachable surface that at least ``k`` of the env's path's views cover, two
    of them from directions apart (:func:`scanrl.view_selection.k_seen`), each view counted by what
    it covers alone."""
    from scanrl.bounds.views import ViewMasks
    from scanrl.view_selection import overlap_share

    seen = ViewMasks(env)
    views = list(dict.fromkeys(env.path))
    return overlap_share(np.stack([seen(p) for p in views]), k, np.stack([p.position() for p in views]),
                         env.target.gt_points)


def _run_planner(env, baseline: str | None, goal: float, max_views: int, beam: int, overlap: int,
                 overlap_goal: float, max_angle: float) -> str:
    """Scan ``env`` with ``baseline`` (the ceiling's exact search, or a baseline of
    :mod:`scanrl.baselines`) or, with None, the views chosen for the mesh; returns the planner's
    name."""
    from scanrl.baselines import run_episode

    if baseline == "ceiling":
        return _run_ceiling(env, goal, max_views - 1, beam)
    if baseline is not None:
        run_episode(env, baseline, max_steps=max_views - 1)
        return baseline
    return _run_selected(env, goal, max_views, overlap, overlap_goal, max_angle)


def _run_selected(env, goal: float, max_views: int, overlap: int, overlap_goal: float, max_angle: float) -> str:
    """Scan with the views :func:`scanrl.view_selection.select_views` chooses for the mesh, in
    their order (densified to ``max_angle``); returns the planner's name."""
    from scanrl.view_selection import densify, select_views

    views = densify(select_views(env, goal, max_views, overlap, overlap_goal), max_angle)[:max_views]
    env.reset(seed=0)
    for p in views[1:]:
        env.visit(p)
    return "views (chosen for the mesh)"


def _top_up(env, goal: float, overlap: int, overlap_goal: float, max_views: int) -> int:
    """Follow the env's path (a policy's or a baseline's) with the views
    :func:`scanrl.view_selection.top_up` adds for overlap, the path flown again without its repeated
    views (a pose seen twice adds nothing to a drone's photographs); returns how many distinct views
    the path had."""
    from scanrl.view_selection import top_up

    path = list(dict.fromkeys(env.path))
    extra = top_up(env, path, goal, overlap, overlap_goal, max_views)
    for p in path[1:] + extra:   # top_up left the env reset: the same views fuse to the same grid
        env.visit(p)
    return len(path)


def _run_ceiling(env, goal: float, limit: int, beam: int) -> str:
    """Scan with the ceiling's sequence: the exact search's (:func:`scanrl.bounds.exact_fewest`,
    the beam search of ``beam`` its incumbent), or where no sequence of ``limit`` steps reaches
    ``goal``, the beam search's best; returns the planner's name, with its proof status."""
    from scanrl.baselines import run_episode
    from scanrl.bounds import exact_fewest, fewest_steps

    b = exact_fewest(env, goal=goal, max_steps=limit, beam=beam)
    if b.upper is not None:
        actions = b.actions
        name = "ceiling (exact: proven fewest)" if b.proven else f"ceiling (exact: {b.lower}-{b.upper} steps)"
    else:
        actions = fewest_steps(env, goal=goal, max_steps=limit, beam=beam, best_if_unreached=True).actions
        name = f"ceiling (beam {beam}: no sequence found reaches the goal)"
    replay = iter(actions)
    run_episode(env, lambda _env, _obs: next(replay), max_steps=len(actions))
    return name


def frame_pose(frame: PlanFrame, scene_c2w: np.ndarray) -> np.ndarray:
    """A camera-to-world (4, 4) in scene units -> the same camera in the mesh's frame and units."""
    out = np.eye(4)
    out[:3, :3] = frame.rotation_to_mesh(scene_c2w[:3, :3])
    out[:3, 3] = frame.scene_to_mesh(scene_c2w[None, :3, 3])[0]
    return out


def _look(frame: PlanFrame, c2w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(look-at point, up vector) of a view in the mesh's frame: the orbit's centre, and the
    image's up (the camera's -y, OpenCV axes)."""
    target = frame.scene_to_mesh(np.zeros((1, 3)))[0]
    return target, -c2w[:3, 1]


def yaw_pitch(c2w: np.ndarray, frame: PlanFrame) -> tuple[float, float]:
    """The view direction's heading and pitch in degrees, in the z-up metres frame: yaw from +x
    towards +y, pitch up from the horizontal (negative looking down)."""
    d = frame.rotation @ c2w[:3, 2]
    return math.degrees(math.atan2(d[1], d[0])), math.degrees(math.asin(max(-1.0, min(1.0, d[2]))))


def write_plan(plan: Plan, out: str | Path, origin=None) -> Path:
    """Write every output file of ``plan`` into a new folder ``out`` (see the module doc),
    renamed into place when complete; refuses an ``out`` that exists and is not empty.
    ``origin``: a :class:`scanrl.flight.Origin` to put the flight on the map."""
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise PlanError(out, "exists and is not empty: pick another --out (nothing is overwritten)")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        _write_all(plan, tmp)
        _write_flight(plan, tmp, origin)
        if out.exists():
            out.rmdir()
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _write_all(plan: Plan, d: Path) -> None:
    cam, frame = plan.camera, plan.frame
    views = []
    flown = 0.0
    waypoints = []
    for i, (c2w, cov) in enumerate(zip(plan.poses, plan.coverage, strict=True)):
        if i:
            flown += float(np.linalg.norm(c2w[:3, 3] - plan.poses[i - 1][:3, 3]))
        look, up = _look(frame, c2w)
        yaw, pitch = yaw_pitch(c2w, frame)
        views.append({"index": i, "image": f"view_{i:03d}.png", "position": c2w[:3, 3].tolist(),
                      "quaternion_wxyz": matrix_to_quaternion(c2w[:3, :3]).tolist(),
                      "look_at": look.tolist(), "up": up.tolist(), "coverage": cov})
        x, y, z = (float(c) for c in c2w[:3, 3])
        waypoints.append({"index": i, "x": x, "y": y, "z": z, "yaw_deg": round(yaw, 4), "pitch_deg": round(pitch, 4),
                          "distance_flown": round(flown, 6)})
    doc = {"mesh": str(plan.mesh), "mesh_sha256": sha256_file(plan.mesh),
           "frame": frame.as_dict(), "planner": plan.planner, "planner_sha256": plan.planner_sha256,
           "coverage_of": "the reachable surface: the ground-truth points some pose of the pose set can cover",
           "reachable_share": plan.reachable_share, "coverage_goal": plan.goal, "final_coverage": plan.coverage[-1],
           "final_coverage_all_surface": plan.final_coverage_all, "solved": plan.solved,
           "overlap_views": plan.overlap, "overlap_share": plan.overlap_share,
           "planner_views": plan.planner_views or len(views), "planner_coverage": plan.planner_coverage,
           "views_count": len(views), "distance_flown": flown, "watertight": plan.watertight,
           "orientation": "camera-to-world, OpenCV axes: x right, y down, z forward (the view direction)",
           "intrinsics": {"model": "PINHOLE", "width": cam.width, "height": cam.height, "fx": cam.fx, "fy": cam.fy,
                          "cx": cam.cx, "cy": cam.cy},
           "views": views}
    (d / "path.json").write_text(json.dumps(doc, indent=1) + "\n")
    _write_colmap(plan, d)
    with open(d / "waypoints.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, list(waypoints[0]))
        w.writeheader()
        w.writerows(waypoints)
    _write_ply(d / "reconstruction.ply", plan.reconstruction)
    _plot(plan, d)


def _write_flight(plan: Plan, d: Path, origin) -> None:
    from scanrl.flight import waypoints_enu, write_litchi, write_waypoints

    frame = plan.frame
    pos = np.array([frame.to_metres_z_up(c2w[None, :3, 3])[0] for c2w in plan.poses])
    dirs = [frame.rotation @ c2w[:3, 2] for c2w in plan.poses]
    rows = waypoints_enu(pos, dirs, origin)
    write_waypoints(rows, d / "waypoints_enu.csv")
    if origin is not None:
        write_litchi(rows, d / "litchi.csv")


def _write_colmap(plan: Plan, d: Path) -> None:
    cam = plan.camera
    params = " ".join(repr(float(x)) for x in (cam.fx, cam.fy, cam.cx, cam.cy))
    (d / "cameras.txt").write_text("# Camera list: CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
                                   f"1 PINHOLE {cam.width} {cam.height} {params}\n")
    lines = ["# Image list: IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME (world-to-camera), then its "
             "POINTS2D[] (none: the views are planned, not yet taken)"]
    for i, c2w in enumerate(plan.poses):
        r_wc = c2w[:3, :3].T
        t_wc = -r_wc @ c2w[:3, 3]
        q = matrix_to_quaternion(r_wc)
        nums = " ".join(repr(float(x)) for x in (*q, *t_wc))
        lines.append(f"{i + 1} {nums} 1 view_{i:03d}.png")
        lines.append("")
    (d / "images.txt").write_text("\n".join(lines) + "\n")
    buf = io.StringIO()
    buf.write("# 3D point list: POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] (the fused surface points)\n")
    for k, p in enumerate(plan.reconstruction):
        buf.write(f"{k + 1} {float(p[0])!r} {float(p[1])!r} {float(p[2])!r} 128 128 128 0\n")
    (d / "points3D.txt").write_text(buf.getvalue())


def _write_ply(path: Path, pts: np.ndarray) -> None:
    head = (f"ply\nformat binary_little_endian 1.0\ncomment scanrl plan: fused surface points, mesh units\n"
            f"element vertex {len(pts)}\nproperty float x\nproperty float y\nproperty float z\nend_header\n")
    path.write_bytes(head.encode() + np.asarray(pts, dtype="<f4").tobytes())


def _plot(plan: Plan, d: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from scanrl.plots import save_figure

    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot(range(1, len(plan.coverage) + 1), [100 * c for c in plan.coverage], marker="o")
    ax.axhline(100 * plan.goal, color="grey", ls="--", lw=1, label=f"goal {100 * plan.goal:g}%")
    ax.set(xlabel="views", ylabel="surface coverage (%)", title=f"{plan.mesh.name}: {plan.planner}", ylim=(0, 100))
    ax.legend(loc="lower right")
    save_figure(fig, d / "coverage.png")
    frame = plan.frame
    v = frame.to_metres_z_up(plan.mesh_vertices)
    cams = np.array([frame.to_metres_z_up(p[None, :3, 3])[0] for p in plan.poses])
    # the mesh drawn as points spread over its surface by area (a box's 8 vertices would not show it)
    tri = v[plan.mesh_faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    rng = np.random.default_rng(0)
    pick = rng.choice(len(tri), size=6000, p=area / area.sum())
    ab = rng.random((6000, 2))
    ab = np.where(ab.sum(1, keepdims=True) > 1, 1 - ab, ab)
    sub = tri[pick, 0] + ab[:, :1] * (tri[pick, 1] - tri[pick, 0]) + ab[:, 1:] * (tri[pick, 2] - tri[pick, 0])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    # drawn in waypoints_enu.csv's frame: east the z-up mesh's +x, north its +y, metres from the footprint's centre
    for ax, (i, j, title) in zip(axes, ((0, 1, "from above"), (0, 2, "from the south")), strict=True):
        ax.scatter(sub[:, i], sub[:, j], s=0.5, c="0.6")
        ax.plot(cams[:, i], cams[:, j], "-", c="tab:blue", lw=1)
        ax.scatter(cams[:, i], cams[:, j], c=np.arange(len(cams)), cmap="viridis", s=24, zorder=3)
        for k, p in enumerate(cams):
            ax.annotate(str(k), p[[i, j]], fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set(title=title, xlabel="east (m)", ylabel="north (m)" if j == 1 else "up (m)", aspect="equal")
    fig.suptitle(f"{plan.mesh.name}: {len(cams)} views, {100 * plan.coverage[-1]:.1f}% coverage ({plan.planner})")
    save_figure(fig, d / "path.png")
    plt.close("all")


def warn_if_not_watertight(plan: Plan) -> None:
    if not plan.watertight:
        print(f"scanrl plan: warning: {plan.mesh} is not watertight; it was planned all the same (coverage is "
              "measured on its surface points)", file=sys.stderr)
