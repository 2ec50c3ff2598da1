"""Texture quality control: can structure-from-motion reconstruct the house from its textures?

For each (batch, set), 2 representative houses (a deterministic choice) are rendered from 108
views on a circular path (36 azimuths x 3 elevations) over a plain background, with no textured
ground. A ground would let SfM register every image of an untextured house while covering 1%
of it. pycolmap then runs SIFT on the CPU, matches each view with its neighbours along the
circular path (the circle closed, see :func:`view_pairs`) and runs incremental mapping. A
house passes when enough images register, the SfM cameras land on the true ones after a
similarity alignment, and above all the aligned SfM points cover the house's ground-truth
surface. Thresholds are config fields; see the README for the measurements behind them.
"""
from __future__ import annotations

import json
import shutil
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from houses3k.render import Camera, Scene, framing_distance, orbit_pose


@dataclass
class QCConfig:
    """Texture QC settings."""

    width: int = field(default=480, metadata={"help": "rendered view width (px)"})
    height: int = field(default=360, metadata={"help": "rendered view height (px)"})
    azimuths: int = field(default=36, metadata={"help": "views per ring"})
    elevations_deg: tuple[float, ...] = field(default=(12.0, 30.0, 50.0), metadata={"help": "ring elevations"})
    distance_factor: float = field(default=0.55, metadata={"help": "camera distance as a multiple of the framing distance"})
    max_features: int = field(default=4096, metadata={"help": "SIFT features per image"})
    first_octave: int = field(default=-1, metadata={"help": "SIFT's first octave: -1 doubles the image first (COLMAP's default), 0 starts at the rendered size"})
    upright: bool = field(default=False, metadata={"help": "SIFT without orientation: the QC cameras never roll"})
    neighbours: int = field(default=2, metadata={"help": "each view is matched with the views up to this many azimuth steps ahead, at every elevation (the circle closes)"})
    min_pose_inliers: int = field(default=15, metadata={"help": "2D-3D inliers a view needs to register (COLMAP: 30)"})
    min_pose_inlier_ratio: float = field(default=0.1, metadata={"help": "share of a view's 2D-3D matches that must be inliers (COLMAP: 0.25); the camera-error check catches a wrong pose"})
    max_runtime_s: float = field(default=120.0, metadata={"help": "cap on incremental mapping (s)"})
    min_registered: float = field(default=0.9, metadata={"help": "share of views that must register"})
    max_camera_error: float = field(default=0.02, metadata={"help": "mean camera-centre error after alignment, as a share of the camera distance"})
    coverage_threshold_m: float = field(default=0.25, metadata={"help": "GT point covered if an aligned SfM point is this close (m)"})
    min_coverage: float = field(default=0.3, metadata={"help": "share of GT points that must be covered"})
    supersample: int = field(default=2, metadata={"help": "anti-aliasing of the renders"})

    @property
    def n_views(self) -> int:
        return self.azimuths * len(self.elevations_deg)


@dataclass
class QCResult:
    house: str
    registered: int
    views: int
    points: int
    reprojection_error_px: float
    camera_error: float
    sfm_coverage: float
    passed: bool
    seconds: float
    detail: float = 1.0
    variant: int = 0
    contrast: float = 0.0
    tries: int = 1
    failure: str = ""


def view_pairs(cfg: QCConfig) -> list[tuple[int, int]]:
    """Image pairs to match, indexed like :func:`view_poses`: each view with the other
    elevations at its azimuth and with every view up to ``neighbours`` azimuth steps ahead,
    wrapping past 360 degrees so the path's two ends meet (sequential matching never links
    them, and one feature-poor view then cuts the whole circle)."""
    n_el = len(cfg.elevations_deg)

    def index(k: int, e: int) -> int:   # the snake order of view_poses
        k %= cfg.azimuths
        return k * n_el + (e if k % 2 == 0 else n_el - 1 - e)

    pairs = set()
    for k in range(cfg.azimuths):
        for e in range(n_el):
            for dk in range(0, cfg.neighbours + 1):
                for e2 in range(n_el):
                    a, b = index(k, e), index(k + dk, e2)
                    if a != b:
                        pairs.add((min(a, b), max(a, b)))
    return sorted(pairs)


def view_poses(house, cfg: QCConfig) -> tuple[np.ndarray, Camera]:
    """(N, 4, 4) camera-to-world poses of the QC path in snake order, and the camera."""
    cam = Camera().resized(cfg.width, cfg.height)
    lo, hi = house.geometry.bounds
    radius = float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))
    target = (0.0, 0.0, float(hi[2]) * 0.4)
    d = framing_distance(radius, cam) * cfg.distance_factor
    poses = []
    els = list(cfg.elevations_deg)
    for k in range(cfg.azimuths):
        az = 360.0 * k / cfg.azimuths
        for el in (els if k % 2 == 0 else els[::-1]):   # snake: neighbours in order are neighbours in space
            poses.append(orbit_pose(az, el, d, target))
    return np.stack(poses), cam


def render_views(house, cfg: QCConfig, out_dir: Path, flat_grey: bool = False) -> tuple[list[str], np.ndarray, Camera]:
    poses, cam = view_poses(house, cfg)
    scene = Scene.from_house(house, ground=False, flat_grey=flat_grey)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = []
    for i, pose in enumerate(poses):   # a view at a time: big ray buffers cost more in page faults than they save
        # one thread: the QC runs houses side by side, one per core
        img = scene.render(pose, cam, supersample=cfg.supersample, outputs=("rgb",), nthreads=1)["rgb"][0]
        name = f"view_{i:03d}.png"
        Image.fromarray(img).save(out_dir / name, compress_level=1)   # a scratch file, read once
        names.append(name)
    return names, poses, cam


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
    from scipy.spatial import cKDTree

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


def check_house(house, gt_points: np.ndarray, cfg: QCConfig, keep_dir: Path | None = None,
                flat_grey: bool = False) -> tuple[QCResult, dict[str, Any]]:
    """Render, reconstruct and judge one house (in memory)."""
    import time

    t0 = time.perf_counter()
    work = Path(tempfile.mkdtemp(prefix="houses3k-qc-"))
    try:
        img_dir = work / "images"
        names, poses, cam = render_views(house, cfg, img_dir, flat_grey=flat_grey)
        rec = run_sfm(img_dir, names, cam, work, cfg)
        ev = evaluate(rec, names, poses, gt_points, cfg)
        if keep_dir is not None:
            keep_dir.mkdir(parents=True, exist_ok=True)
            shutil.copy(img_dir / names[1], keep_dir / "sample_view.png")
            ev["sample_pose"], ev["camera"] = poses[1], cam
            # the true depth of the sample view, so the overlay shows only points the view sees
            ev["sample_depth"] = Scene.from_house(house, ground=False).render(
                poses[1], cam, outputs=("depth",), nthreads=1)["depth"][0]
    finally:
        shutil.rmtree(work, ignore_errors=True)
    n = cfg.n_views
    reasons = []
    if ev["registered"] < cfg.min_registered * n:
        reasons.append(f"registered {ev['registered']}/{n} ({ev['registered'] / n:.0%}) < {cfg.min_registered:.0%}")
    if not ev["camera_error"] <= cfg.max_camera_error:
        reasons.append(f"camera error {ev['camera_error']:.3f} > {cfg.max_camera_error}")
    if ev["sfm_coverage"] < cfg.min_coverage:
        reasons.append(f"SfM coverage {ev['sfm_coverage']:.2f} < {cfg.min_coverage}")
    res = QCResult(house=str(house.id), registered=ev["registered"], views=n, points=ev["points"],
                   reprojection_error_px=ev["reprojection_error_px"], camera_error=ev["camera_error"],
                   sfm_coverage=ev["sfm_coverage"], passed=not reasons, seconds=time.perf_counter() - t0,
                   detail=float(house.meta["texture"]["detail"]), variant=int(house.meta["texture"]["variant"]),
                   contrast=float(house.meta["texture"].get("contrast", 0.0)), failure="; ".join(reasons))
    return res, ev


def overlay_picture(sample: Path, points: np.ndarray, pose: np.ndarray, cam: Camera, out: Path,
                    depth: np.ndarray | None = None) -> None:
    """The sample view with the aligned SfM points projected over it (red), side by side.
    With the view's true ``depth`` (H, W), points behind the visible surface (by more than
    2% + 5 cm) are left out: the far side's points would otherwise show through."""
    img = Image.open(sample).convert("RGB")
    arr = np.asarray(img).copy()
    if len(points):
        w2c = np.linalg.inv(pose)
        pc = points @ w2c[:3, :3].T + w2c[:3, 3]
        front = pc[:, 2] > 1e-3
        u = (pc[front, 0] / pc[front, 2] * cam.fx + cam.cx).astype(int)
        v = (pc[front, 1] / pc[front, 2] * cam.fy + cam.cy).astype(int)
        ok = (u >= 0) & (u < cam.width) & (v >= 0) & (v < cam.height)
        if depth is not None:
            z = pc[front, 2]
            seen = np.zeros_like(ok)
            seen[ok] = z[ok] <= depth[v[ok], u[ok]] * 1.02 + 0.05
            ok &= seen
        arr[v[ok], u[ok]] = (230, 30, 30)
    side = Image.new("RGB", (cam.width * 2 + 8, cam.height), (255, 255, 255))
    side.paste(img, (0, 0))
    side.paste(Image.fromarray(arr), (cam.width + 8, 0))
    side.save(out)


def representatives(batch: int, set_: str, seed: int = 0, k: int = 2) -> list[int]:
    """The ``k`` geometry numbers checked for a (batch, set): a deterministic draw."""
    from houses3k.seeding import rng_for

    return sorted((rng_for(seed, "qc", batch, set_).choice(50, size=k, replace=False) + 1).tolist())


def config_digest(cfg: QCConfig) -> str:
    """Short hash of the QC settings: cached results are only reused under the same ones."""
    import hashlib

    return hashlib.sha256(json.dumps(asdict(cfg), sort_keys=True).encode()).hexdigest()[:10]


def texture_tag(detail: float, variant: int, contrast: float) -> str:
    """File-name tag of a texture setting, e.g. ``d1.6_v1_c1``."""
    return f"d{detail:g}_v{variant}" + (f"_c{contrast:g}" if contrast else "")


def _qc_task(hid: str, seed: int, detail: float, variant: int, contrast: float, cfg: QCConfig,
             pictures: str) -> dict[str, Any]:
    from houses3k.groundtruth import ground_truth_points
    from houses3k.house import build_house

    house = build_house(hid, seed=seed, detail=detail, variant=variant, contrast=contrast)
    gt, _ = ground_truth_points(house.geometry, seed)
    tag = f"{hid}_{texture_tag(detail, variant, contrast)}"
    keep = Path(pictures) / tag
    res, ev = check_house(house, gt, cfg, keep_dir=keep)
    overlay_picture(keep / "sample_view.png", ev["aligned_points"], ev["sample_pose"], ev["camera"],
                    Path(pictures) / f"{tag}.png", depth=ev["sample_depth"])
    shutil.rmtree(keep, ignore_errors=True)
    return asdict(res)


def _result_path(results_dir: Path, hid: str, detail: float, variant: int, contrast: float,
                 cfg: QCConfig) -> Path:
    """Where one house's result under one texture setting and QC config is cached."""
    return results_dir / f"{hid}_{texture_tag(detail, variant, contrast)}_{config_digest(cfg)}.json"


def _record(overrides: dict[str, dict[str, Any]], key: tuple[int, str], st: dict[str, Any]) -> None:
    """Put a set's texture settings, tries and history in the dataset's overrides (all 50 houses)."""
    b, s = key
    entry = {"detail": st["detail"], "variant": st["variant"], "contrast": st["contrast"],
             "tries": st["tries"], "history": st["history"]}
    for n in range(1, 51):
        overrides[f"BAT{b}_SET{s}_HOUSE{n}"] = dict(entry)


def _try_score(rs: list[dict[str, Any]]) -> tuple[int, float]:
    """Houses passed, then registered share plus SfM coverage: which texture did best."""
    return (sum(r["passed"] for r in rs),
            sum(min(1.0, r["registered"] / max(1, r["views"])) + r["sfm_coverage"] for r in rs))


def _best_try(key: tuple[int, str], st: dict[str, Any], last: list[dict[str, Any]], results_dir: Path,
              cfg: QCConfig, seed: int) -> tuple[dict[str, Any], list[dict[str, Any]]] | None:
    """The texture settings of a set's best try and their results, or None if it is the last
    try's (earlier tries' results are read back from the per-house cache)."""
    b, s = key
    best_params = {k: st[k] for k in ("detail", "variant", "contrast")}
    best, best_score = None, _try_score(last)
    for h in st["history"]:
        params = {"detail": h["detail"], "variant": h["variant"], "contrast": h.get("contrast", 0.0)}
        rs = []
        for n in representatives(b, s, seed):
            path = _result_path(results_dir, f"BAT{b}_SET{s}_HOUSE{n}", params["detail"], params["variant"],
                                params["contrast"], cfg)
            if path.exists():
                rs.append(json.loads(path.read_text()))
        if len(rs) == len(last) and _try_score(rs) > best_score:
            best, best_score, best_params = rs, _try_score(rs), params
    return None if best is None else (best_params, best)


def run_qc(out: Path, cfg: QCConfig = QCConfig(), seed: int = 0, batches: list[int] | None = None,
           sets: list[str] | None = None, max_tries: int = 3, workers: int = 0, progress: bool = True,
           reexport: bool = True, executor: str = "local", ray_address: str | None = None) -> dict[str, Any]:
    """QC every (batch, set) of the dataset in ``out``, redesign failing sets, write the report."""
    from tqdm import tqdm

    from houses3k.atomic import write_text
    from houses3k.executor import run_tasks
    from houses3k.export.house_files import dumps
    from houses3k.naming import SETS, HouseId
    from houses3k.redesigns import texture_entry, texture_params
    from houses3k.vocabulary import load_vocabulary

    batches = batches or list(range(1, 13))
    sets = sets or list(SETS)
    qc_dir = out / "qc"
    pictures = qc_dir / "pictures"
    results_dir = qc_dir / "results"
    pictures.mkdir(parents=True, exist_ok=True)
    results_dir.mkdir(parents=True, exist_ok=True)
    ov_path = out / "texture_overrides.json"
    overrides: dict[str, dict[str, Any]] = json.loads(ov_path.read_text()) if ov_path.exists() else {}
    vocab = load_vocabulary()
    state = {}
    for b in batches:
        for s in sets:
            # the textures the dataset holds: a redesign an earlier run recorded, else an adopted
            # one (assets/modules/texture_redesigns.toml), else the defaults
            hid = HouseId(b, s, 1)
            p = texture_params(hid, seed, vocab, overrides)
            entry = texture_entry(hid, seed, vocab, overrides)
            # a redesign recorded in the dataset keeps its history, so an interrupted run still
            # re-exports the sets it changed
            history = list(overrides.get(str(hid), {}).get("history", []))
            state[(b, s)] = {"tries": int(entry.get("tries", 1)), "history": history, **p.as_dict()}
    final: dict[str, dict[str, Any]] = {}
    pending = set(state)
    bar = tqdm(total=len(state) * 2, desc="houses3k qc", unit="house", disable=not progress)
    while pending:
        tasks, cached = [], []
        for (b, s) in sorted(pending):
            st = state[(b, s)]
            for n in representatives(b, s, seed):
                hid = f"BAT{b}_SET{s}_HOUSE{n}"
                path = _result_path(results_dir, hid, st["detail"], st["variant"], st["contrast"], cfg)
                if path.exists():
                    cached.append(json.loads(path.read_text()))
                else:
                    tasks.append((hid, seed, st["detail"], st["variant"], st["contrast"], cfg, str(pictures)))
        got = list(cached)
        for task, res in run_tasks(_qc_task, tasks, workers, executor, ray_address):
            hid = task[0]
            write_text(_result_path(results_dir, hid, *task[2:5], cfg), dumps(res))
            got.append(res)
            bar.update()
        bar.update(len(cached))
        by_set: dict[tuple[int, str], list[dict]] = {}
        for r in got:
            b = int(r["house"][3:r["house"].index("_")])
            s = r["house"].split("_SET")[1][0]
            by_set.setdefault((b, s), []).append(r)
        nxt = set()
        for key in sorted(pending):
            st = state[key]
            rs = by_set.get(key, [])
            for r in rs:
                r["tries"] = st["tries"]
                final[r["house"]] = r
            if all(r["passed"] for r in rs):
                continue
            if st["tries"] >= max_tries:
                # out of tries: keep the texture that did best, which is not always the last
                # (a stronger redesign can register fewer views)
                best = _best_try(key, st, rs, results_dir, cfg, seed)
                if best is not None:
                    params, best_rs = best
                    st.update(params)
                    for r in best_rs:
                        final[r["house"]] = {**r, "tries": st["tries"]}
                    _record(overrides, key, st)
                    write_text(ov_path, dumps(overrides))
                continue
            st["history"].append({"detail": st["detail"], "variant": st["variant"], "contrast": st["contrast"],
                                  "failures": [f"{r['house']}: {r['failure']}" for r in rs if not r["passed"]]})
            # more variation, re-seeded paints and noise, and variation of a fixed size: raising
            # the detail alone leaves a dark membrane roof dark and flat
            st["detail"] = round(st["detail"] * 1.6, 3)
            st["variant"] += 1
            st["contrast"] = round(st["contrast"] + 1.0, 3)
            st["tries"] += 1
            _record(overrides, key, st)
            write_text(ov_path, dumps(overrides))
            bar.total += 2
            nxt.add(key)
        pending = nxt
    bar.close()
    changed = sorted(k for k, st in state.items() if st["history"])
    if reexport and changed:
        from houses3k.generate import GenerateConfig, generate

        for b, s in changed:   # the dataset on disk must hold the textures that passed
            generate(GenerateConfig(out=out, batches=str(b), sets=s, seed=seed, progress=progress, workers=workers,
                                    executor=executor, ray_address=ray_address or ""))
    report = {"config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()},
              "seed": seed, "houses": [final[k] for k in sorted(final)],
              "redesigned": [{"batch": b, "set": s, "history": state[(b, s)]["history"],
                              "final": {k: state[(b, s)][k] for k in ("detail", "variant", "contrast")}}
                             for b, s in changed],
              "passed": sum(r["passed"] for r in final.values()), "total": len(final)}
    write_text(qc_dir / "report.json", dumps(report))
    write_text(qc_dir / "report.md", report_markdown(report))
    write_text(qc_dir / "texture_redesigns.toml", redesigns_toml(state, final, seed))
    return report


def redesigns_toml(state: dict[tuple[int, str], dict[str, Any]], final: dict[str, dict[str, Any]], seed: int) -> str:
    """Every set whose textures are not the defaults, in the format of
    ``assets/modules/texture_redesigns.toml``: copying the file there adopts the redesigns, so
    a fresh generation (and a house built in memory) carries the textures that passed."""
    lines = ["# Texture redesigns adopted from `houses3k qc` (see houses3k/redesigns.py).", ""]
    for (b, s), st in sorted(state.items()):
        if (st["detail"], st["variant"], st["contrast"]) == (1.0, 0, 0.0):
            continue
        rs = [r for r in final.values() if r["house"].startswith(f"BAT{b}_SET{s}_")]
        outcome = ", ".join(f"{r['house']} {'passes' if r['passed'] else 'fails'} "
                            f"({r['registered']}/{r['views']} views, {r['sfm_coverage']:.0%} coverage)" for r in rs)
        failed = "; ".join(f"try {i + 1}: " + ", ".join(h["failures"]) for i, h in enumerate(st["history"])) \
            or "an earlier QC run"
        now = (st["detail"], st["variant"], st["contrast"])
        # an earlier try's settings, kept because the later ones did worse (also after a resume)
        kept = any((h["detail"], h["variant"], h.get("contrast", 0.0)) == now for h in st["history"])
        after = (f"After {st['tries']} tries, the best kept (detail {now[0]:g}, variant {now[1]}, "
                 f"contrast {now[2]:g})" if kept else f"After try {st['tries']}")
        reason = f"failed: {failed}. {after}: {outcome}".replace('"', "'")
        lines += [f"[BAT{b}_SET{s}]", f"seed = {seed}", f"detail = {float(st['detail'])!r}",
                  f"variant = {int(st['variant'])}", f"contrast = {float(st['contrast'])!r}",
                  f"tries = {int(st['tries'])}", f'reason = "{reason}"', ""]
    return "\n".join(lines)


def report_markdown(report: dict[str, Any]) -> str:
    lines = [f"# Texture QC: {report['passed']} / {report['total']} houses pass", "",
             f"Criteria: registered >= {report['config']['min_registered']:.0%} of "
             f"{report['config']['azimuths'] * len(report['config']['elevations_deg'])} views, camera error <= "
             f"{report['config']['max_camera_error']} of the camera distance, SfM coverage >= "
             f"{report['config']['min_coverage']:.0%} of GT points within {report['config']['coverage_threshold_m']} m.", ""]
    by_batch: dict[int, list] = {}
    for r in report["houses"]:
        by_batch.setdefault(int(r["house"][3:r["house"].index("_")]), []).append(r)
    for b in sorted(by_batch):
        lines += [f"## Batch {b}", "", "| house | registered | points | reproj. px | camera err | SfM coverage | tries | result |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for r in by_batch[b]:
            lines.append(f"| {r['house']} | {r['registered']}/{r['views']} | {r['points']} | "
                         f"{r['reprojection_error_px']:.2f} | {r['camera_error']:.3f} | {r['sfm_coverage']:.1%} | "
                         f"{r['tries']} | {'pass' if r['passed'] else 'FAIL: ' + r['failure']} |")
        lines.append("")
        for r in by_batch[b][::2]:
            tag = texture_tag(r["detail"], r["variant"], r.get("contrast", 0.0))
            lines.append(f"![{r['house']}](pictures/{r['house']}_{tag}.png)")
        lines.append("")
    if report["redesigned"]:
        lines += ["## Redesigned sets", ""]
        for d in report["redesigned"]:
            lines.append(f"- batch {d['batch']} set {d['set']}: {len(d['history'])} redesign(s), final detail "
                         f"{d['final']['detail']}, variant {d['final']['variant']}, contrast {d['final']['contrast']}; "
                         "failures: "
                         + "; ".join(f for h in d["history"] for f in h["failures"]))
    return "\n".join(lines) + "\n"
