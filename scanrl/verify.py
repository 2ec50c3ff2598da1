"""``scanrl plan --verify``: do the planned views reconstruct? The views are rendered from the
textured mesh with the plan's camera, structure from motion is run on them (the texture QC's
pycolmap pipeline, every pair matched), and the reconstruction is measured against the plan.

- ``registered``: the share of planned views SfM registered;
- ``camera_error``: the registered cameras' mean distance from the planned ones after a similarity
  alignment, as a share of the mean camera distance;
- ``sfm_coverage``: the share of the plan's ground truth (the reachable surface) within the env's
  coverage threshold of an aligned SfM point, beside the plan's fused coverage.

The mesh's own texture is used where it has one (an OBJ as Houses3K writes it, or any mesh trimesh
reads with a texture); a mesh without one is given seeded noise, one band of it for each of the six
directions a face can face, since SfM finds no features on plain grey (and repeats would match
the wrong walls).
"""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from groundwork.seeding import rng_for

#: The rendered views' width (pixels), the plan camera's field of view and aspect kept: a drone's
#: 5,000-pixel frames at this width take SfM seconds, not minutes, and the env's 160-pixel depth
#: camera is too coarse for features.
RENDER_WIDTH = 640
_BAND = 1024          # pixels a side of each direction's band of the noise texture
#: Anti-aliasing of the renders, as the texture QC's.
SUPERSAMPLE = 2


def _noise_texture(rng: np.random.Generator) -> np.ndarray:
    """(BAND, 6 * BAND, 3) uint8: multi-scale value noise, six bands side by side."""
    size = (_BAND, 6 * _BAND)
    out = np.zeros(size, dtype=np.float32)
    for cell, amp in ((4, 0.35), (16, 0.25), (64, 0.2), (256, 0.15)):
        g = rng.random((size[0] // cell + 2, size[1] // cell + 2), dtype=np.float32)
        out += amp * np.asarray(Image.fromarray(g, "F").resize(size[::-1], Image.BICUBIC))
    hue = rng.random((3,), dtype=np.float32) * 0.3 + 0.55
    rgb = np.clip(out[..., None] * hue[None, None, :] * 1.4, 0, 1)
    return (rgb * 255).astype(np.uint8)


def _noise_uv(v: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3, 2) UVs: each face projected on the plane across its dominant normal, into that
    direction's band of :func:`_noise_texture`."""
    tri = v[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    axis = np.argmax(np.abs(n), axis=1)
    band = axis * 2 + (n[np.arange(len(n)), axis] < 0)
    lo, ext = v.min(0), np.maximum(np.ptp(v, axis=0), 1e-9)
    q = (tri - lo) / ext                                          # (F, 3, 3) in [0, 1]
    plane = np.array([[1, 2], [0, 2], [0, 1]])[axis]              # the two axes across the normal
    a = np.take_along_axis(q, plane[:, None, :1].repeat(3, 1), axis=2)[..., 0]
    b = np.take_along_axis(q, plane[:, None, 1:].repeat(3, 1), axis=2)[..., 0]
    u = (band[:, None] + 0.02 + 0.96 * a) / 6.0
    return np.stack([u, 0.02 + 0.96 * b], axis=-1)


def textured_scene(mesh_path: Path, frame, seed: int = 0):
    """(Scene in the plan's local frame: metres, z up, the footprint's centre at the origin;
    whether the texture is the mesh's own). ``frame``: the plan's :class:`scanrl.plan.PlanFrame`."""
    from houses3k.export.obj import read_obj
    from houses3k.render.scene import Scene

    if mesh_path.suffix.lower() == ".obj":
        try:
            v, f, uv, tex, mats = read_obj(mesh_path)
            if tex is not None:
                return Scene(frame.to_metres_z_up(v), f, uv, tex, mats, ground_size=0.0), True
        except ValueError:
            pass   # not an OBJ as Houses3K writes it: trimesh's reading below
    from scanrl.plan import load_mesh

    loaded = load_mesh(mesh_path, frame.units, frame.up)[0]
    v, f = frame.to_metres_z_up(np.asarray(loaded.vertices, dtype=np.float64)), np.asarray(loaded.faces)
    visual = getattr(loaded, "visual", None)
    image = getattr(getattr(visual, "material", None), "image", None)
    if getattr(visual, "uv", None) is not None and image is not None:
        return Scene(v, f, np.asarray(visual.uv)[f], np.asarray(image.convert("RGB")), None, ground_size=0.0), True
    return Scene(v, f, _noise_uv(v, f), _noise_texture(rng_for(seed, "verify-texture")), None, ground_size=0.0), False


def _local_pose(frame, c2w: np.ndarray) -> np.ndarray:
    """A camera-to-world (4, 4) in the mesh's frame -> the plan's local frame (metres, z up)."""
    out = np.eye(4)
    out[:3, :3] = frame.rotation @ c2w[:3, :3]
    out[:3, 3] = frame.to_metres_z_up(c2w[None, :3, 3])[0]
    return out


def verify(plan, keep: Path | None = None) -> dict[str, Any]:
    """Render ``plan``'s views of its mesh, run SfM on them and measure it (see the module doc).
    ``keep``: a folder to copy the rendered views into."""
    from houses3k.qc.sfm import reconstruct

    frame = plan.frame
    scene, own = textured_scene(Path(plan.mesh), frame)
    cam = plan.camera.resized(RENDER_WIDTH, max(16, round(RENDER_WIDTH * plan.camera.height / plan.camera.width)))
    poses = np.stack([_local_pose(frame, c2w) for c2w in plan.poses])
    work = Path(tempfile.mkdtemp(prefix="scanrl-verify-"))
    try:
        images = work / "images"
        images.mkdir()
        names = []
        for i, pose in enumerate(poses):
            img = scene.render(pose, cam, supersample=SUPERSAMPLE, outputs=("rgb",))["rgb"][0]
            names.append(f"view_{i:03d}.png")
            Image.fromarray(img).save(images / names[-1], compress_level=1)
        ev = reconstruct(images, names, cam, poses, frame.to_metres_z_up(plan.gt_points),
                         plan.coverage_threshold / frame.scale)
        registered = [names.index(n) for n in ev["registered_names"]]
        if keep is not None:
            shutil.copytree(images, keep / "views", dirs_exist_ok=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return {"views": len(names), "registered": ev["registered"] / max(1, len(names)),
            "registered_views": ev["registered"], "camera_error": ev["camera_error"],
            "sfm_coverage": ev["sfm_coverage"], "fused_coverage": plan.coverage[-1], "sfm_points": ev["points"],
            "reprojection_error_px": ev["reprojection_error_px"], "texture": "the mesh's" if own else "seeded noise",
            "render_width": cam.width, "registered_index": registered, "aligned_points": ev["aligned_points"],
            "planned_positions": poses[:, :3, 3]}


def plot_verify(result: dict[str, Any], plan, path: Path) -> None:
    """From above and from the south: the planned cameras (registered ones filled), the SfM
    points aligned to the plan, over the mesh's ground truth (grey), in the plan's local frame."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from scanrl.plots import save_figure

    gt = plan.frame.to_metres_z_up(plan.gt_points)
    cams, pts = result["planned_positions"], np.asarray(result["aligned_points"]).reshape(-1, 3)
    reg = np.zeros(len(cams), dtype=bool)
    reg[result["registered_index"]] = True
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    for ax, (i, j, title) in zip(axes, ((0, 1, "from above"), (0, 2, "from the south")), strict=True):
        ax.scatter(gt[:, i], gt[:, j], s=0.3, c="0.75")
        if len(pts):
            ax.scatter(pts[:, i], pts[:, j], s=1.5, c="tab:orange", label="SfM points, aligned")
        ax.scatter(cams[~reg, i], cams[~reg, j], facecolors="none", edgecolors="tab:red", s=30, label="not registered")
        ax.scatter(cams[reg, i], cams[reg, j], c="tab:blue", s=30, label="registered")
        ax.set(title=title, xlabel="east (m)", ylabel="north (m)" if j == 1 else "up (m)", aspect="equal")
    axes[0].legend(loc="upper right", fontsize=7)
    fig.suptitle(f"{Path(plan.mesh).name}: {int(reg.sum())} of {len(cams)} views registered, SfM coverage "
                 f"{100 * result['sfm_coverage']:.1f}% (fused {100 * result['fused_coverage']:.1f}%)")
    save_figure(fig, path)
    plt.close("all")
