"""A contact sheet of a shape set: every shape in a 3/4 view, plain grey on grass, labelled with
its name, family and size, rendered with :mod:`houses3k.render`."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw
from tqdm import tqdm

from houses3k.render.camera import Camera, framing_distance, orbit_pose
from houses3k.render.scene import Scene
from houses3k.shapes.collection import read_shape_mesh


def render_shape(vertices: np.ndarray, faces: np.ndarray, width: int, height: int,
                 azimuth_deg: float = 30.0, elevation_deg: float = 25.0) -> np.ndarray:
    """A 3/4 view of a body framed to fit: (height, width, 3) uint8."""
    hi = vertices.max(axis=0)
    radius = float(np.linalg.norm(np.maximum(np.abs(vertices.min(axis=0)), np.abs(hi))))
    cam = Camera().resized(width, height)
    pose = orbit_pose(azimuth_deg, elevation_deg, framing_distance(radius * 0.9, cam, margin=1.0),
                      (0.0, 0.0, float(hi[2]) * 0.4))
    scene = Scene(vertices, faces, ground_size=3.0 * radius)
    return scene.render(pose, cam, supersample=2, outputs=("rgb",))["rgb"][0]


def shape_sheet(out: str | Path, manifest: dict, columns: int = 6, tile: tuple[int, int] = (240, 180),
                progress: bool = True) -> np.ndarray:
    """Every shape of the set under ``out`` (as its ``manifest`` lists them), ``columns`` a row."""
    shapes = manifest["shapes"]
    tw, th = tile
    label_h = 30
    rows = -(-len(shapes) // columns)
    sheet = Image.new("RGB", (tw * columns, (th + label_h) * rows), (250, 250, 248))
    draw = ImageDraw.Draw(sheet)
    for k, s in enumerate(tqdm(shapes, desc="shape sheet", unit="shape", disable=not progress)):
        v, f = read_shape_mesh(Path(out) / f"{s['name']}.obj")
        x, y = (k % columns) * tw, (k // columns) * (th + label_h)
        sheet.paste(Image.fromarray(render_shape(v, f, tw, th)), (x, y))
        size = " x ".join(f"{d:.0f}" if d >= 10 else f"{d:.1f}" for d in s["size_m"])
        draw.text((x + 4, y + th + 2), f"{s['name']}  {s['family']}\n{size} m", fill=(20, 20, 20))
    return np.asarray(sheet)
