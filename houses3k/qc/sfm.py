"""Structure from motion with pycolmap, alignment to the true cameras and the pass criteria.
"""
from __future__ import annotations

import dataclasses
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from houses3k.qc.config import QCConfig
from houses3k.qc.views import view_pairs
from houses3k.render.camera import Camera


def umeyama(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Similarity (s, R, t) minimising |s R src + t - dst|^2 over (N, 3) point pairs."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    xs, xd = src - mu_s, dst - mu_d
    cov = xd.T @ xs / len(src)
    U, S, Vt = np.linalg.svd(cov)
    D = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        D[2, 2] = -1
    R = U @ D @ Vt
    var = (xs ** 2).sum() / len(src)
    s = float(np.trace(np.diag(S) @ D) / var) if var > 0 else 1.0
    return s, R, mu_d - s * R @ mu_s


@dataclass
class SfMRun:
    """What one structure-from-motion run gives the criteria.

    ``reconstruction``: the largest pycolmap reconstruction, or None; ``seconds``: the wall time
    of each phase (``extract``, ``match``, ``map``); ``pairs`` (P, 2) the view indices of the
    pairs that passed the geometric check, ``pair_rotation`` (P, 3, 3) the relative rotation
    (camera 2 from camera 1) each pair's check estimated, NaN where it gave none; ``matches`` and
    ``inlier_matches``: the descriptor matches over all matched pairs and those that passed.
    """

    reconstruction: Any
    seconds: dict[str, float]
    pairs: np.ndarray
    pair_rotation: np.ndarray
    matches: int
    inlier_matches: int


def _match(pycolmap, db: Path, names: list[str], work: Path, cfg: QCConfig) -> None:
    matching = pycolmap.FeatureMatchingOptions()
    matching.num_threads = 1
    verification = pycolmap.TwoViewGeometryOptions()
    verification.compute_relative_pose = True   # the wrong-pair criterion compares it with the truth
    verification.ransac.random_seed = 0
    if cfg.matching == "exhaustive":
        pycolmap.match_exhaustive(db, matching_options=matching, verification_options=verification,
                                  device=pycolmap.Device.cpu)
        return
    pair_file = work / "pairs.txt"
    pair_file.write_text("".join(f"{names[a]} {names[b]}\n" for a, b in view_pairs(cfg) if b < len(names)))
    pairing = pycolmap.ImportedPairingOptions()
    pairing.match_list_path = str(pair_file)
    pycolmap.match_image_pairs(db, matching_options=matching, pairing_options=pairing,
                               verification_options=verification, device=pycolmap.Device.cpu)


def _pair_geometry(pycolmap, db: Path, names: list[str]) -> tuple[np.ndarray, np.ndarray, int, int]:
    """The verified pairs (P, 2) as view indices, their relative rotations (P, 3, 3), and the
    raw and verified match counts, read back from the database."""
    index = {n: i for i, n in enumerate(names)}
    database = pycolmap.Database.open(db)
    try:
        view_of = {im.image_id: index[im.name] for im in database.read_all_images() if im.name in index}
        matches, inliers = int(database.num_matches()), int(database.num_inlier_matches())
        pairs, rots = [], []
        for pair_id, tvg in zip(*database.read_two_view_geometries(), strict=True):
            if len(tvg.inlier_matches) == 0:
                continue
            a, b = pycolmap.pair_id_to_image_pair(pair_id)
            if a not in view_of or b not in view_of:
                continue
            pairs.append((view_of[a], view_of[b]))
            try:
                rot = np.asarray(tvg.cam2_from_cam1.rotation.matrix(), dtype=np.float64)
            except (AttributeError, RuntimeError, ValueError):
                rot = np.full((3, 3), np.nan)
            rots.append(rot if np.all(np.isfinite(rot)) else np.full((3, 3), np.nan))
    finally:
        database.close()
    return (np.asarray(pairs, dtype=np.int64).reshape(-1, 2), np.asarray(rots).reshape(-1, 3, 3),
            matches, inliers)


def run_sfm(image_dir: Path, names: list[str], cam: Camera, work: Path, cfg: QCConfig) -> SfMRun:
    """pycolmap: SIFT on the CPU, matching (the path's neighbouring views, or every pair),
    incremental mapping."""
    # pycolmap: heavy, and only the texture QC runs structure from motion
    import pycolmap

    pycolmap.logging.minloglevel = 2   # errors only: its progress lines would bury ours

    db = work / "database.db"
    if db.exists():
        db.unlink()
    seconds = {}
    t0 = time.perf_counter()
    reader = pycolmap.ImageReaderOptions()
    reader.camera_model = "PINHOLE"
    reader.camera_params = f"{cam.fx},{cam.fy},{cam.cx},{cam.cy}"
    extraction = pycolmap.FeatureExtractionOptions()
    extraction.sift.max_num_features = cfg.max_features
    extraction.sift.first_octave = cfg.first_octave
    extraction.sift.upright = cfg.upright
    extraction.num_threads = 1
    pycolmap.extract_features(db, image_dir, image_names=names, camera_mode=pycolmap.CameraMode.SINGLE,
                              reader_options=reader, extraction_options=extraction, device=pycolmap.Device.cpu)
    seconds["extract"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    _match(pycolmap, db, names, work, cfg)
    seconds["match"] = time.perf_counter() - t0
    pairs, rots, matches, inliers = _pair_geometry(pycolmap, db, names)
    t0 = time.perf_counter()
    opts = pycolmap.IncrementalPipelineOptions()
    opts.multiple_models = False
    opts.num_threads = 1
    opts.ba_refine_focal_length = False
    opts.ba_refine_principal_point = False
    opts.ba_refine_extra_params = False
    # the intrinsics are exact: estimating the focal length in each new view's pose is
    # degenerate where the view sees one plane (a box house's wall), and such views then
    # fail to register although they match their neighbours with hundreds of inliers
    opts.mapper.abs_pose_refine_focal_length = False
    opts.mapper.abs_pose_refine_extra_params = False
    # a view that sees one wall, its neighbours the wall and the roof, shares few triangulated
    # points with them: COLMAP's 30 inliers at 25% leave a box house's far side unregistered
    opts.mapper.abs_pose_min_num_inliers = cfg.min_pose_inliers
    opts.mapper.abs_pose_min_inlier_ratio = cfg.min_pose_inlier_ratio
    opts.max_runtime_seconds = int(cfg.max_runtime_s)
    opts.random_seed = 0            # deterministic RANSAC and mapping
    opts.extract_colors = False
    out = work / "sparse"
    out.mkdir(exist_ok=True)
    recs = pycolmap.incremental_mapping(db, image_dir, out, options=opts)
    seconds["map"] = time.perf_counter() - t0
    rec = max(recs.values(), key=lambda r: r.num_reg_images()) if recs else None
    return SfMRun(rec, seconds, pairs, rots, matches, inliers)


def pair_rotation_errors(run: SfMRun, poses: np.ndarray) -> np.ndarray:
    """(P,) degrees between each verified pair's estimated relative rotation and the true one
    (inf where the check estimated none)."""
    if not len(run.pairs):
        return np.zeros(0)
    r = poses[:, :3, :3]                                   # camera-to-world, x right, y down, z ahead
    true = np.einsum("pji,pjk->pik", r[run.pairs[:, 1]], r[run.pairs[:, 0]])   # cam2_from_cam1
    cos = (np.einsum("pij,pij->p", true, np.nan_to_num(run.pair_rotation, nan=0.0)) - 1.0) / 2.0
    angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return np.where(np.isfinite(run.pair_rotation).all(axis=(1, 2)), angle, np.inf)


def wrong_pairs(run: SfMRun, poses: np.ndarray, max_angle_deg: float) -> np.ndarray:
    """(P,) bool: the verified pairs whose estimated relative rotation is more than
    ``max_angle_deg`` from the true one (or that estimated none): matches the geometric check
    accepted between views they do not relate, which is what a repeating texture makes."""
    return pair_rotation_errors(run, poses) > max_angle_deg


def evaluate(run: SfMRun, names: list[str], poses: np.ndarray, gt_points: np.ndarray,
             cfg: QCConfig) -> dict[str, Any]:
    """The criteria's figures: registered views, reprojection error, camera error after a
    similarity alignment of the SfM cameras to the true ones, the share of GT points near an
    aligned SfM point, the share of descriptor matches the geometric check rejected and the
    share of verified pairs that relate views wrongly (:func:`wrong_pairs`)."""
    errors = pair_rotation_errors(run, poses)
    wrong = errors > cfg.wrong_pair_deg
    out = {"registered": 0, "points": 0, "reprojection_error_px": float("nan"), "camera_error": float("inf"),
           "sfm_coverage": 0.0, "aligned_points": np.zeros((0, 3)),
           "verified_pairs": int(len(run.pairs)), "pair_rotation_error_deg": errors,
           "wrong_pair_share": float(wrong.mean()) if len(wrong) else 0.0,
           "rejected_match_share": 1.0 - run.inlier_matches / run.matches if run.matches else 1.0,
           "phase_seconds": {k: round(v, 3) for k, v in run.seconds.items()}}
    rec = run.reconstruction
    if rec is None:
        return out
    index = {n: i for i, n in enumerate(names)}
    sfm_c, true_c = [], []
    for image in rec.images.values():
        if not image.has_pose:
            continue
        i = index.get(image.name)
        if i is None:
            continue
        sfm_c.append(np.asarray(image.projection_center()))
        true_c.append(poses[i][:3, 3])
    out["registered"] = len(sfm_c)
    out["points"] = int(rec.num_points3D())
    out["reprojection_error_px"] = float(rec.compute_mean_reprojection_error())
    if len(sfm_c) < 3:
        return out
    sfm_c, true_c = np.asarray(sfm_c), np.asarray(true_c)
    s, R, t = umeyama(sfm_c, true_c)
    aligned_c = (s * (R @ sfm_c.T)).T + t
    dist = float(np.linalg.norm(true_c, axis=1).mean())
    out["camera_error"] = float(np.linalg.norm(aligned_c - true_c, axis=1).mean() / dist)
    pts = np.asarray([p.xyz for p in rec.points3D.values()]).reshape(-1, 3)
    aligned = (s * (R @ pts.T)).T + t if len(pts) else pts
    out["aligned_points"] = aligned
    if len(aligned):
        d, _ = cKDTree(aligned).query(gt_points, k=1)
        out["sfm_coverage"] = float((d <= cfg.coverage_threshold_m).mean())
    return out


def reconstruct(image_dir: Path, names: list[str], cam: Camera, poses: np.ndarray, gt_points: np.ndarray,
                coverage_threshold_m: float, matching: str = "exhaustive") -> dict[str, Any]:
    """Structure from motion on any posed, rendered views: :func:`run_sfm` with the QC's settings
    (``matching``: every pair, or the QC's path neighbours) and :func:`evaluate` against the true
    camera-to-world ``poses`` (N, 4, 4) and ``gt_points`` (P, 3), in metres; adds
    ``registered_names``, the views SfM registered."""
    cfg = dataclasses.replace(QCConfig(), matching=matching, width=cam.width, height=cam.height,
                              coverage_threshold_m=float(coverage_threshold_m))
    work = Path(tempfile.mkdtemp(prefix="houses3k-sfm-"))
    try:
        run = run_sfm(Path(image_dir), names, cam, work, cfg)
        ev = evaluate(run, names, poses, gt_points, cfg)
        rec = run.reconstruction
        ev["registered_names"] = sorted(im.name for im in (rec.images.values() if rec is not None else ())
                                        if im.has_pose and im.name in names)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return ev
