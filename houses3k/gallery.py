"""Pictures of the dataset: a preview of one house and a contact sheet of one house per batch
and texture set, rendered with :mod:`houses3k.render`."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw
from tqdm import tqdm

from houses3k.core.atomic import atomic_path
from houses3k.house import build_geometry, build_house
from houses3k.model.ids import HouseId
from houses3k.model.vocabulary import load_vocabulary
from houses3k.render.camera import Camera, framing_distance, orbit_pose
from houses3k.render.scene import Scene


def render_house(house, width: int = 640, height: int = 480, azimuth_deg: float = 30.0,
                 elevation_deg: float = 22.0, supersample: int = 2, ground: bool = True) -> np.ndarray:
    """A 3/4 view of ``house`` framed to fit: (height, width, 3) uint8."""
    cam = Camera().resized(width, height)
    lo, hi = house.geometry.bounds
    radius = float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))
    target = (0.0, 0.0, float(hi[2]) * 0.4)
    pose = orbit_pose(azimuth_deg, elevation_deg, framing_distance(radius, cam, margin=0.82), target)
    scene = Scene.from_house(house, ground=ground)
    return scene.render(pose, cam, supersample=supersample, outputs=("rgb",))["rgb"][0]


def save_png(image: np.ndarray, path: str | Path) -> Path:
    path = Path(path)
    with atomic_path(path) as tmp:
        Image.fromarray(image).save(tmp, format="PNG")
    return path


def contact_sheet(batches: list[int], sets: list[str], number_for_batch, seed: int = 0,
                  tile: tuple[int, int] = (256, 192), progress: bool = True) -> np.ndarray:
    """Rows = batches, columns = sets; ``number_for_batch(b)`` picks the geometry shown."""

    vocab = load_vocabulary()
    tw, th = tile
    label_w, head_h = 150, 24
    sheet = Image.new("RGB", (label_w + tw * len(sets), head_h + th * len(batches)), (250, 250, 248))
    draw = ImageDraw.Draw(sheet)
    for j, s in enumerate(sets):
        draw.text((label_w + j * tw + tw // 2 - 20, 6), f"Set {s}", fill=(20, 20, 20))
    bar = tqdm(total=len(batches) * len(sets), desc="gallery", unit="house", disable=not progress)
    for i, b in enumerate(batches):
        n = number_for_batch(b)
        geo = build_geometry(b, n, seed, vocab)
        draw.text((6, head_h + i * th + th // 2 - 14), f"Batch {b}\n{vocab.batches[b]['name']}\nhouse {n}",
                  fill=(20, 20, 20))
        for j, s in enumerate(sets):
            house = build_house(HouseId(b, s, n), seed=seed, vocab=vocab, geometry=geo)
            img = render_house(house, tw, th, supersample=2)
            sheet.paste(Image.fromarray(img), (label_w + j * tw, head_h + i * th))
            bar.update()
    bar.close()
    return np.asarray(sheet)

