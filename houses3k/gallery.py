"""Pictures of the dataset: a preview of one house, a contact sheet of one house per batch and
texture set, and one of every structure type seen from four sides, rendered with
:mod:`houses3k.render`."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw
from tqdm import tqdm

from groundwork.atomic import atomic_path
from houses3k.builder import build_geometry, build_house
from houses3k.design.sampler import sample_design
from houses3k.model.ids import HouseId
from houses3k.model.vocabulary import load_vocabulary
from houses3k.render.camera import Camera, framing_distance, orbit_pose
from houses3k.render.scene import Scene


def render_house(house, width: int = 640, height: int = 480, azimuth_deg: float = 30.0,
                 elevation_deg: float = 22.0, supersample: int = 2, ground: bool = True) -> np.ndarray:
    """A 3/4 view of ``house`` framed to fit: (height, width, 3) uint8."""
    lo, hi = house.geometry.bounds
    radius = float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))
    return render_view(house, width, height, (0.0, 0.0, float(hi[2]) * 0.4), azimuth_deg, elevation_deg,
                       radius * 0.82, supersample, ground)


def render_view(house, width: int, height: int, target, azimuth_deg: float, elevation_deg: float,
                radius_m: float, supersample: int = 2, ground: bool = True) -> np.ndarray:
    """``house`` seen from the orbit around ``target`` (x, y, z m, the house's frame) at the
    distance that fits a sphere of ``radius_m`` in view: (height, width, 3) uint8."""
    cam = Camera().resized(width, height)
    pose = orbit_pose(azimuth_deg, elevation_deg, framing_distance(radius_m, cam, margin=1.0), target)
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


def _veranda_view(d):
    p = d.porch
    s = 1.0 if p.wrap_side == "right" else -1.0
    corner = (p.wrap_x + s * p.depth * 0.5, p.y0 + p.depth * 0.5, p.deck_z + 1.0)
    return corner, 45.0 * s % 360.0, 12.0, 1.6 * p.depth + 1.5


def _loggia_view(d):
    lg = d.loggias[0]
    return (((lg.x0 + lg.x1) / 2, lg.y - lg.depth / 2, (lg.floor_z + lg.ceiling_z) / 2), 20.0, 8.0,
            0.75 * max(lg.x1 - lg.x0, lg.ceiling_z - lg.floor_z) + lg.depth)


def _carport_view(d):
    c = d.carports[0]
    return ((c.x + c.side * c.width / 2, (c.y0 + c.y1) / 2, c.height * 0.6), (90.0 - 35.0) * c.side % 360.0, 10.0,
            0.7 * max(c.width, c.y1 - c.y0, c.height))


def _jetty_view(d):
    j = d.jetties[0]
    # from just below the first floor and off to the +x side, so the storey standing out over the
    # wall below shows along the run, with its beam, in the eave's shadow
    azimuth = 30.0 if j.side > 0 else 150.0
    return ((j.x1 - 3.0, (j.y + j.face_y) / 2, j.z), azimuth, -3.0, 1.6 * j.z)


#: A close view of the first of each hard-to-scan part that the whole-house views show too small
#: to make out: design -> (target (x, y, z) m in the design's frame, azimuth and elevation
#: (degrees) of the view, radius (m) of what it frames). The front of a house faces +y.
CLOSE_UPS = {"veranda": _veranda_view, "loggia": _loggia_view, "carport": _carport_view, "jetty": _jetty_view}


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


def structure_sheet(seed: int = 0, tile: tuple[int, int] = (320, 240), progress: bool = True) -> np.ndarray:
    """Rows = structure types and :data:`PARTS`, columns = :data:`SIDES` and, for the parts of
    :data:`CLOSE_UPS`, a close view of the part: the first house of each (set A)."""
    vocab = load_vocabulary()
    found = first_of_each_structure(seed, vocab)
    tw, th = tile
    label_w, head_h = 170, 24
    sheet = Image.new("RGB", (label_w + tw * (len(SIDES) + 1), head_h + th * len(found)), (250, 250, 248))
    draw = ImageDraw.Draw(sheet)
    for j, side in enumerate([s for _, s in SIDES] + ["close up"]):
        draw.text((label_w + j * tw + tw // 2 - 30, 6), side, fill=(20, 20, 20))
    views = sum((len(SIDES) + (k in CLOSE_UPS)) for k, v in found.items() if v is not None)
    bar = tqdm(total=views, desc="structures", unit="view", disable=not progress)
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
        if name in CLOSE_UPS:
            target, az, el, radius = CLOSE_UPS[name](house.geometry.design)
            target = np.asarray(target, dtype=float) - house.geometry.offset
            img = render_view(house, tw, th, target, az, el, radius)
            sheet.paste(Image.fromarray(img), (label_w + len(SIDES) * tw, y))
            bar.update()
    bar.close()
    return np.asarray(sheet)

