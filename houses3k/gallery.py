"""Pictures of the dataset: a preview of one house, a contact sheet of one house per batch and
texture set, and one of every structure type seen from four sides, rendered with
:mod:`houses3k.render`."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw
from tqdm import tqdm

from houses3k.core.atomic import atomic_path
from houses3k.design.sampler import sample_design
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


#: The four sides of a structure sheet: azimuths (degrees) of front-right, back-right,
#: back-left and front-left three-quarter views.
SIDES = ((30.0, "front right"), (120.0, "back right"), (210.0, "back left"), (300.0, "front left"))


#: The parts that make a house hard to scan, each with the test a design passes to have it.
PARTS = {
    "veranda": lambda d: d.porch is not None and d.style.get("porch") == "veranda" and bool(d.porch.wrap_side),
    "loggia": lambda d: bool(d.loggias),
    "carport": lambda d: bool(d.carports),
    "jetty": lambda d: bool(d.jetties),
    "balcony": lambda d: bool(d.balconies),
}


def first_of_each_structure(seed: int = 0, vocab=None) -> dict[str, tuple[int, int] | None]:
    """Each structure type of the vocabulary, then each of :data:`PARTS` -> the first (batch,
    geometry number) whose design has it, batch by batch and number by number, or None if no
    batch uses it."""
    vocab = vocab or load_vocabulary()
    found: dict[str, tuple[int, int] | None] = dict.fromkeys([*vocab.structures, *PARTS])
    for b in sorted(vocab.batches):
        for n in range(1, 51):
            design = sample_design(vocab, b, n, seed)
            names = [design.style["structure"]] + [k for k, has in PARTS.items() if has(design)]
            for name in names:
                if found.get(name) is None:
                    found[name] = (b, n)
        if all(found.values()):
            break
    return found


def structure_sheet(seed: int = 0, tile: tuple[int, int] = (256, 192), progress: bool = True) -> np.ndarray:
    """Rows = structure types and :data:`PARTS`, columns = :data:`SIDES`: the first house of each
    (set A)."""
    vocab = load_vocabulary()
    found = first_of_each_structure(seed, vocab)
    tw, th = tile
    label_w, head_h = 170, 24
    sheet = Image.new("RGB", (label_w + tw * len(SIDES), head_h + th * len(found)), (250, 250, 248))
    draw = ImageDraw.Draw(sheet)
    for j, (_, side) in enumerate(SIDES):
        draw.text((label_w + j * tw + tw // 2 - 30, 6), side, fill=(20, 20, 20))
    bar = tqdm(total=len(SIDES) * sum(v is not None for v in found.values()), desc="structures", unit="view",
               disable=not progress)
    for i, (name, where) in enumerate(found.items()):
        y = head_h + i * th
        if where is None:
            draw.text((6, y + th // 2 - 8), f"{name}\nused by no batch", fill=(120, 20, 20))
            continue
        b, n = where
        house = build_house(HouseId(b, "A", n), seed=seed, vocab=vocab)
        draw.text((6, y + th // 2 - 14), f"{name}\n{house.id}\n{vocab.batches[b]['name']}", fill=(20, 20, 20))
        for j, (az, _) in enumerate(SIDES):
            sheet.paste(Image.fromarray(render_house(house, tw, th, azimuth_deg=az)), (label_w + j * tw, y))
            bar.update()
    bar.close()
    return np.asarray(sheet)

