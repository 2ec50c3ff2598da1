"""A contact sheet of a shape set: every shape in a 3/4 view, plain grey (or painted with a texture
set) on grass, labelled with its name, family and size, rendered with :mod:`houses3k.render`."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw
from tqdm import tqdm

from houses3k.render.camera import Camera, framing_distance, orbit_pose
from houses3k.render.scene import Scene
from houses3k.shapes.collection import read_shape_mesh
from houses3k.shapes.shape import ShapeId, build_shape


def render_shape(vertices: np.ndarray, faces: np.ndarray, width: int, height: int,
                 azimuth_deg: float = 30.0, elevation_deg: float = 25.0, paint=None) -> np.ndarray:
    """A 3/4 view of a body framed to fit: (height, width, 3) uint8; ``paint``: its (uv, texture,
    face material) (:func:`houses3k.shapes.texture.texture_shape`), else plain grey."""
    hi = vertices.max(axis=0)
    radius = float(np.linalg.norm(np.maximum(np.abs(vertices.min(axis=0)), np.abs(hi))))
    cam = Camera().resized(width, height)
    pose = orbit_pose(azimuth_deg, elevation_deg, framing_distance(radius * 0.9, cam, margin=1.0),
                      (0.0, 0.0, float(hi[2]) * 0.4))
    uv, texture, material = paint if paint is not None else (None, None, None)
    scene = Scene(vertices, faces, uv, texture, material, ground_size=3.0 * radius)
    return scene.render(pose, cam, supersample=2, outputs=("rgb",))["rgb"][0]


def shape_sheet(out: str | Path, manifest: dict, columns: int = 6, tile: tuple[int, int] = (240, 180),
                progress: bool = True, texture_set: str | None = None) -> np.ndarray:
    """Every shape of the set under ``out`` (as its ``manifest`` lists them), ``columns`` a row;
    with ``texture_set``, each built again and painted with that set."""
    shapes = manifest["shapes"]
    tw, th = tile
    label_h = 30
    rows = -(-len(shapes) // columns)
    sheet = Image.new("RGB", (tw * columns, (th + label_h) * rows), (250, 250, 248))
    draw = ImageDraw.Draw(sheet)
    for k, s in enumerate(tqdm(shapes, desc="shape sheet", unit="shape", disable=not progress)):
        x, y = (k % columns) * tw, (k // columns) * (th + label_h)
        if texture_set is None:
            v, f = read_shape_mesh(Path(out) / f"{s['name']}.obj")
            paint = None
        else:
            from houses3k.shapes.texture import texture_shape

            built = build_shape(ShapeId.parse(s["name"]))
            v, f, paint = built.vertices, built.faces, texture_shape(built, texture_set)
        sheet.paste(Image.fromarray(render_shape(v, f, tw, th, paint=paint)), (x, y))
        size = " x ".join(f"{d:.0f}" if d >= 10 else f"{d:.1f}" for d in s["size_m"])
        draw.text((x + 4, y + th + 2), f"{s['name']}  {s['family']}\n{size} m", fill=(20, 20, 20))
    return np.asarray(sheet)
