"""Structure from motion with pycolmap, alignment to the true cameras and the pass criteria.
"""
from __future__ import annotations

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


def run_sfm(image_dir: Path, names: list[str], cam: Camera, work: Path, cfg: QCConfig):
    """pycolmap: SIFT on the CPU, matching of the path's neighbouring views, incremental
    mapping. Returns the largest reconstruction or None."""
    # pycolmap: heavy, and only the texture QC runs structure from motion
    import pycolmap

    pycolmap.logging.minloglevel = 2   # errors only: its progress lines would bury ours

    db = work / "database.db"
    if db.exists():
        db.unlink()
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
    pair_file = work / "pairs.txt"
    pair_file.write_text("".join(f"{names[a]} {names[b]}\n" for a, b in view_pairs(cfg) if b < len(names)))
    pairing = pycolmap.ImportedPairingOptions()
    pairing.match_list_path = str(pair_file)
    matching = pycolmap.FeatureMatchingOptions()
    matching.num_threads = 1
    pycolmap.match_image_pairs(db, matching_options=matching, pairing_options=pairing, device=pycolmap.Device.cpu)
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
    if not recs:
        return None
    return max(recs.values(), key=lambda r: r.num_reg_images())


def evaluate(rec, names: list[str], poses: np.ndarray, gt_points: np.ndarray, cfg: QCConfig) -> dict[str, Any]:
    """Registered views, reprojection error, camera error after a similarity alignment of the
    SfM cameras to the true ones, and the share of GT points near an aligned SfM point."""
    out = {"registered": 0, "points": 0, "reprojection_error_px": float("nan"), "camera_error": float("inf"),
           "sfm_coverage": 0.0, "aligned_points": np.zeros((0, 3))}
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
