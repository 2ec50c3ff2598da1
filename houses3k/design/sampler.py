"""Sampling a house design: the concrete dimensions of every volume, roof, opening and feature.

A design depends only on (dataset seed, batch, geometry number), never on the texture set, so
the 5 sets of one geometry share it exactly. Categorical choices (structure, roof, walls,
windows) cycle through a per-batch shuffled deck built from the batch's weights, so the 50
geometries of a batch cover its whole style family instead of clustering on the likeliest
combination; continuous dimensions are drawn from the geometry's own stream.

Frame: metres, z up, ground at z = 0, the street front faces +y. The main volume is centred
on the origin before the final recentring of the footprint.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from groundwork.seeding import derive_seed, rng_for
from houses3k.design.roofline import (
    eave_z,
    ridge_z,
    surface_z,
    wall_underside_z,
)
from houses3k.mesh.solids import Face, axis_face
from houses3k.model.design import (
    Balcony,
    Carport,
    Chimney,
    Dormer,
    HouseDesign,
    Jetty,
    Loggia,
    Opening,
    Porch,
    RoofSpec,
    Volume,
)
from houses3k.model.vocabulary import Vocabulary

WING_OVERLAP_M = 0.4   # wings reach this far into the main volume so the union is one body
WING_INSET_M = 0.3     # wings stop short of the main volume's corners to avoid coplanar walls
EDGE_MARGIN_M = 0.6    # free wall left at each end of a facade
WINDOW_GAP_M = 0.45    # least wall between two openings


def _u(rng: np.random.Generator, r: list[float]) -> float:
    return float(r[0] + (r[1] - r[0]) * rng.random())


def _deck_choice(seed: int, batch: int, what: str, number: int, weights: dict[str, float]) -> str:
    """Choice for geometry ``number`` from a per-batch shuffled deck of ``weights``.

    The deck holds each option in proportion to its weight; geometry n takes card
    (n - 1) mod deck size, so every option shows up across a batch's 50 geometries.
    """
    names = sorted(weights)
    total = sum(weights.values())
    deck: list[str] = []
    for name in names:
        deck += [name] * max(1, round(12 * weights[name] / total))
    order = rng_for(seed, "deck", batch, what).permutation(len(deck))
    return deck[int(order[(number - 1) % len(deck)])]


def _weighted(rng: np.random.Generator, weights: dict[str, float]) -> str:
    names = sorted(weights)
    p = np.array([weights[n] for n in names], dtype=np.float64)
    return names[int(rng.choice(len(names), p=p / p.sum()))]


def _roof_spec(vocab: Vocabulary, style: str, rng: np.random.Generator, overhang: float,
               ridge_axis: str) -> RoofSpec:
    r = vocab.roofs[style]
    shape = r["shape"]
    spec = RoofSpec(style=style, shape=shape, pitch_deg=_u(rng, r["pitch_deg"]),
                    fascia_m=_u(rng, r["fascia_m"]), thickness_m=_u(rng, r["thickness_m"]),
                    overhang_m=overhang, ridge_axis=ridge_axis, parapet_m=_u(rng, r["parapet_m"]),
                    lower_pitch_deg=_u(rng, r["lower_pitch_deg"]),
                    lower_height_m=_u(rng, r["lower_height_m"]),
                    high_side=1 if rng.random() < 0.5 else -1)
    if shape == "flat" and spec.parapet_m > 0:
        spec.overhang_m = 0.0   # a parapet stands on the wall line
    return spec


def _intervals_minus(lo: float, hi: float, blocks: list[tuple[float, float]]) -> list[tuple[float, float]]:
    free = [(lo, hi)]
    for a, b in sorted(blocks):
        nxt = []
        for x, y in free:
            if b <= x or a >= y:
                nxt.append((x, y))
                continue
            if a > x:
                nxt.append((x, a))
            if b < y:
                nxt.append((b, y))
        free = nxt
    return [(x, y) for x, y in free if y - x > 1e-6]


def _face_blocks(face: Face, own: Volume, volumes: list[Volume], z: float) -> list[tuple[float, float]]:
    """u-intervals of an axis-aligned ``face`` hidden by other volumes (and their eaves) that
    stand in front of it at height ``z``."""
    nx, ny = face.normal
    blocks = []
    for v in volumes:
        if v is own:
            continue
        roof_top = v.top_z + v.roof.overhang_m + 3.0
        if roof_top < z:
            continue
        pad = v.roof.overhang_m + 0.35
        x0, x1, y0, y1 = v.x0 - pad, v.x1 + pad, v.y0 - pad, v.y1 + pad
        ox, oy = face.origin
        # the band just outside the face: an occluder reaching into it hides that stretch
        if abs(ny) > 0.5:
            line, n, lo, hi, t, o = oy, ny, y0, y1, face.tangent[0], ox
            c0, c1 = x0, x1
        else:
            line, n, lo, hi, t, o = ox, nx, x0, x1, face.tangent[1], oy
            c0, c1 = y0, y1
        band = sorted((line - 0.1 * n, line + 0.6 * n))
        if hi < band[0] or lo > band[1]:
            continue
        us = sorted(((c - o) * t) for c in (c0, c1))
        blocks.append((us[0], us[1]))
    return blocks


def _place_row(free: list[tuple[float, float]], width: float, spacing: float) -> list[float]:
    """Centres of evenly spaced openings of ``width`` in the free u-intervals."""
    out: list[float] = []
    for a, b in free:
        length = b - a
        if length < width + 0.2:
            continue
        n = max(1, int(round(length / spacing)))
        while n > 1 and n * width + (n - 1) * WINDOW_GAP_M > length:
            n -= 1
        out += [a + length * (i + 0.5) / n for i in range(n)]
    return out


@dataclass
class _Draft:
    """What the sampler's stages share: the batch's style family, the geometry's random stream, the
    choices made so far and the design they build. Metres."""

    vocab: Vocabulary
    style: dict[str, Any]
    rng: np.random.Generator
    choice: dict[str, Any]            # the categorical choices, recorded as ``design.style``
    structure: dict[str, Any]
    wall: dict[str, Any]
    storeys: int = 0
    storey_h: float = 0.0
    plinth: float = 0.0
    width: float = 0.0                # the main volume along x
    depth: float = 0.0                # the main volume along y
    overhang: float = 0.0
    main: Volume | None = None
    design: HouseDesign | None = None
    main_front: Face | None = None
    longest: tuple[float, float] = (0.0, 0.0)   # the main front's longest free stretch (u range)
    door_u: float = 0.0
    door_w: float = 0.0
    door_h: float = 0.0
    wstyle: dict[str, Any] = field(default_factory=dict)


def _choose(vocab: Vocabulary, style: dict[str, Any], rng: np.random.Generator, seed: int, batch: int,
            number: int) -> _Draft:
    """Stage 1: the categorical choices, from the batch's decks and weights."""
    def deck(what: str) -> str:
        return _deck_choice(seed, batch, what, number, style[what])

    structure_name = deck("structures")
    structure = vocab.structures[structure_name]
    wall_name = deck("walls")
    wall = vocab.walls[wall_name]
    roof_style = deck("roofs")
    window_style = deck("windows")
    door_style = deck("doors")
    porch_style = deck("porches")
    if structure["force_porch"] and porch_style == "none":
        porch_style = next(p for p in sorted(style["porches"]) if p != "none") \
            if any(p != "none" for p in style["porches"]) else "front_porch"
    dormer_style = _weighted(rng, style["dormers"])
    chimney_style = _weighted(rng, style["chimneys"])
    balcony_style = _weighted(rng, style["balconies"])
    column_style = _weighted(rng, style["columns"])
    choice = {"batch_style": style["name"], "structure": structure_name, "walls": wall_name,
              "roof": roof_style, "windows": window_style, "doors": door_style, "porch": porch_style,
              "dormers": dormer_style, "chimney": chimney_style, "balcony": balcony_style,
              "columns": column_style}
    return _Draft(vocab, style, rng, choice, structure, wall)


def _size(d: _Draft) -> None:
    """Stage 2: storeys, storey height, plinth, the main volume's footprint and the overhang."""
    vocab, style, rng, c = d.vocab, d.style, d.rng, d.choice
    d.storeys = max(d.structure["min_storeys"], int(rng.integers(style["storeys"][0], style["storeys"][1] + 1)))
    d.storey_h = _u(rng, d.wall["storey_height_m"])
    d.plinth = _u(rng, d.wall["plinth_height_m"])
    if c["porch"] != "none":
        d.plinth = max(d.plinth, _u(rng, vocab.porches[c["porch"]]["deck_m"]))
    d.width = _u(rng, style["width_m"])
    d.depth = _u(rng, style["depth_m"])
    d.overhang = _u(rng, style["overhang_m"])
    if vocab.roofs[c["roof"]]["shape"] in ("mansard", "gambrel"):
        d.overhang = min(d.overhang, 0.35)


def _volumes(d: _Draft, batch: int, number: int, gseed: int) -> None:
    """Stage 3: the main volume, its wings and towers, and the design that holds them."""
    vocab, rng, c = d.vocab, d.rng, d.choice
    W, D, storeys, storey_h, plinth, overhang = d.width, d.depth, d.storeys, d.storey_h, d.plinth, d.overhang
    roof_style = c["roof"]
    main_ridge = "x" if W >= D or vocab.roofs[roof_style]["shape"] == "shed" else "y"
    main = Volume("main", "main", -W / 2, W / 2, -D / 2, D / 2, plinth, storeys, storey_h,
                  _roof_spec(vocab, roof_style, rng, overhang, main_ridge))
    volumes = [main]

    for i, wing in enumerate(d.structure["wing"]):
        side = wing["side"]
        along_len = W if side in ("front", "back") else D
        across_len = D if side in ("front", "back") else W
        kind = wing["kind"]
        if kind == "tower":
            volumes.append(_tower(d, i, wing, main))
            continue
        w = max(3.0, _u(rng, wing["width"]) * along_len)
        dd = max(2.5, _u(rng, wing["depth"]) * across_len)
        w = min(w, along_len - 2 * WING_INSET_M)
        if wing["align"] == "start":
            a0 = -along_len / 2 + WING_INSET_M
        elif wing["align"] == "end":
            a0 = along_len / 2 - WING_INSET_M - w
        else:
            a0 = -w / 2
        a1 = a0 + w
        if side == "front":
            rect = (a0, a1, D / 2 - WING_OVERLAP_M, D / 2 + dd)
        elif side == "back":
            rect = (a0, a1, -D / 2 - dd, -D / 2 + WING_OVERLAP_M)
        elif side == "right":
            rect = (W / 2 - WING_OVERLAP_M, W / 2 + dd, a0, a1)
        else:
            rect = (-W / 2 - dd, -W / 2 + WING_OVERLAP_M, a0, a1)
        if kind == "garage":
            w_storeys, floor_z, w_h = 1, 0.0, max(2.8, storey_h)
        else:
            w_storeys = max(1, storeys + int(rng.integers(wing["storeys"][0], wing["storeys"][1] + 1)))
            floor_z, w_h = plinth + wing["level"] * storey_h, storey_h
        # A wing's ridge runs away from the main volume, so its gable faces out.
        ridge = "y" if side in ("front", "back") else "x"
        w_roof_style = roof_style
        if kind == "garage" and vocab.roofs[roof_style]["shape"] in ("mansard", "gambrel", "pyramid"):
            w_roof_style = "hip"
        w_roof = _roof_spec(vocab, w_roof_style, rng, overhang, ridge)
        if w_roof.shape == "shed":
            w_roof.ridge_axis = "x"
        volumes.append(Volume(f"wing{i}", kind, *rect, floor_z, w_storeys, w_h, w_roof))

    d.main = main
    d.design = HouseDesign(batch=batch, number=number, seed=gseed, volumes=volumes, style={},
                           walls={"name": c["walls"], **d.wall}, trims=vocab.trims, plinth_h=plinth)



def _tower(d: _Draft, i: int, wing: dict[str, Any], main: Volume) -> Volume:
    """Wing ``i`` of the draft when it is a tower: an octagonal turret by the main volume's y1
    side, at the corner or a quarter along it that ``wing["align"]`` names; two draws of the
    draft's random stream, in the order the sampler has always made them."""
    rng = d.rng
    radius = _u(rng, [1.5, 2.2])
    corner_x = main.x1 if wing["align"] == "end" else main.x0
    if wing["align"] == "centre":
        corner_x = main.x0 + 0.25 * d.width
    cx, cy = corner_x, main.y1 - 0.2
    t_storeys = d.storeys + wing["storeys"][0]
    t_roof = RoofSpec(style="turret", shape="pyramid", pitch_deg=_u(rng, [55, 65]),
                      fascia_m=0.15, thickness_m=0.25, overhang_m=0.3, ridge_axis="x")
    return Volume(f"tower{i}", "tower", cx - radius, cx + radius, cy - radius,
                  cy + radius, d.plinth, t_storeys, d.storey_h, t_roof, tower_sides=8)

@dataclass
class _WindowPlan:
    """The windows a house gets: the style and its sampled parameters, width and height (m),
    the spacing of a row (m) and the bay windows still to place (front or back, ground floor
    of the main volume)."""

    style: str
    params: dict[str, Any]
    width: float
    height: float
    spacing: float
    bays: int


def _window_plan(d: _Draft) -> _WindowPlan:
    """The window style (a bay choice becomes bays plus another style) and its sizes."""
    vocab, style, rng, c = d.vocab, d.style, d.rng, d.choice
    win_weights = {k: v for k, v in style["windows"].items() if k != "bay"} or {"sash": 1.0}
    bays = 0
    window_style = c["windows"]
    if window_style == "bay":
        bays = 1 + int(rng.random() < 0.5)
        window_style = _weighted(rng, win_weights)
    c["windows"] = window_style
    wstyle = vocab.windows[window_style]
    win_w, win_h = _u(rng, wstyle["width_m"]), _u(rng, wstyle["height_m"])
    win_params = {**wstyle, "mullions": int(rng.integers(wstyle["mullions"][0], wstyle["mullions"][1] + 1)),
                  "transoms": int(rng.integers(wstyle["transoms"][0], wstyle["transoms"][1] + 1))}
    d.wstyle = wstyle
    return _WindowPlan(window_style, win_params, win_w, win_h, _u(rng, style["window_spacing_m"]), bays)


def _front_door(d: _Draft, dstyle: dict[str, Any]) -> None:
    """The front door: on the longest free stretch of the main volume's front, near its middle."""
    rng, c, design, main = d.rng, d.choice, d.design, d.main
    door_w, door_h = _u(rng, dstyle["width_m"]), _u(rng, dstyle["height_m"])
    main_front = main.faces()["front"]
    free_front = _intervals_minus(EDGE_MARGIN_M, main_front.length - EDGE_MARGIN_M,
                                  _face_blocks(main_front, main, design.volumes, main.floor_z + 1.0))
    longest = max(free_front, key=lambda ab: ab[1] - ab[0]) if free_front else (1.0, main_front.length - 1.0)
    door_u = (longest[0] + longest[1]) / 2 + (longest[1] - longest[0]) * (rng.random() - 0.5) * 0.3
    door_u = min(max(door_u, longest[0] + door_w / 2 + 0.3), longest[1] - door_w / 2 - 0.3)
    design.openings.append(Opening("door", c["doors"], "main", main_front, door_u, main.floor_z,
                                   door_w, min(door_h, d.storey_h - 0.35), dict(dstyle)))
    d.main_front, d.longest, d.door_u, d.door_w, d.door_h = main_front, longest, door_u, door_w, door_h


def _tower_face_looks_out(vol, fname: str, face: Face, main) -> bool:
    """Whether a tower face gets windows: every other side, facing away from the main volume
    and not inside it."""
    mid = face.point(face.length / 2, 0.0)
    away = (mid[0] - main.centre[0]) * face.normal[0] + (mid[1] - main.centre[1]) * face.normal[1]
    inside = main.x0 - 0.2 < mid[0] < main.x1 + 0.2 and main.y0 - 0.2 < mid[1] < main.y1 + 0.2
    return not (away <= 0.5 or inside or int(fname[5:]) % 2)


def _storey_openings(d: _Draft, plan: _WindowPlan, dstyle: dict[str, Any], vol, fname: str, face: Face,
                     k: int) -> None:
    """Storey ``k`` of one face of ``vol``: a garage's door, or a row of windows on the free
    stretches of wall (a bay among them where bays are left)."""
    vocab, rng, design, main = d.vocab, d.rng, d.design, d.main
    fz = vol.floor_z + k * vol.storey_h
    top = fz + vol.storey_h - 0.3
    if vol.kind == "garage":
        if fname == "front":
            g = vocab.doors["garage"] if "garage" in vocab.doors else dstyle
            gw = min(_u(rng, g["width_m"]), face.length - 1.2)
            design.openings.append(Opening("garage", "garage", vol.name, face, face.length / 2,
                                           0.0, gw, min(_u(rng, g["height_m"]), vol.top_z - 0.5), dict(g)))
            return
        w_here, h_here = min(plan.width, 0.9), min(plan.height, 0.8)
    elif vol.tower_sides:
        w_here, h_here = min(plan.width, face.length - 0.5), plan.height
    else:
        w_here, h_here = plan.width, plan.height
    h_here = min(h_here, vol.storey_h - 0.6)
    z0 = max(fz + 0.35, top - h_here)
    if vol.tower_sides:
        us = [face.length / 2] if face.length > w_here + 0.3 else []
    else:
        blocks = _face_blocks(face, vol, design.volumes, z0)
        if vol is main and fname == "front" and k == 0:
            blocks.append((d.door_u - d.door_w / 2 - 0.5, d.door_u + d.door_w / 2 + 0.5))
        free = _intervals_minus(EDGE_MARGIN_M, face.length - EDGE_MARGIN_M, blocks)
        us = _place_row(free, w_here, plan.spacing)
    for u in us:
        if plan.bays and vol is main and fname in ("front", "back") and k == 0 and u + 1.4 < face.length:
            plan.bays -= 1
            design.openings.append(Opening("bay", "bay", vol.name, face, u, z0, min(w_here * 1.6, 2.4), h_here,
                                           {**plan.params, **{"bay": True}}))
        else:
            design.openings.append(Opening("window", plan.style, vol.name, face, u, z0, w_here, h_here,
                                           plan.params))


def _openings(d: _Draft) -> None:
    """Stage 4: the front door, then windows in rows on every free stretch of wall, storey by
    storey; a garage's door; bays on the main volume's ground floor."""
    plan = _window_plan(d)
    dstyle = d.vocab.doors[d.choice["doors"]]
    _front_door(d, dstyle)
    for vol in d.design.volumes:
        for fname, face in vol.faces().items():
            if vol.tower_sides and not _tower_face_looks_out(vol, fname, face, d.main):
                continue
            for k in range(vol.storeys):
                _storey_openings(d, plan, dstyle, vol, fname, face, k)


def _porch(d: _Draft) -> None:
    """Stage 5: the porch (front, wraparound or portico) at the front door."""
    vocab, rng, c, main, storey_h = d.vocab, d.rng, d.choice, d.main, d.storey_h
    porch_style, column_style = c["porch"], c["columns"]
    if porch_style == "none":
        return
    door_u, door_w, door_h, main_front, volumes = d.door_u, d.door_w, d.door_h, d.main_front, d.design.volumes
    p = vocab.porches[porch_style]
    depth = _u(rng, p["depth_m"])
    roof_z = min(main.floor_z + storey_h + 0.15, main.top_z - 0.1)
    door_x = main_front.point(door_u, 0.0)[0]
    if p["layout"] == "portico":
        half = door_w / 2 + 0.9
        x0, x1 = door_x - half, door_x + half
        roof_z = main.floor_z + door_h + 0.45
    else:
        a, b = d.longest
        xa, xb = sorted((main_front.point(a, 0)[0], main_front.point(b, 0)[0]))
        span = max(3.0, _u(rng, p["width"]) * (xb - xa))
        span = min(span, xb - xa + 2 * EDGE_MARGIN_M - 0.2)
        x0 = min(max(door_x - span / 2, xa - EDGE_MARGIN_M + 0.1), xb + EDGE_MARGIN_M - 0.1 - span)
        x1 = x0 + span
    porch = Porch(layout=p["layout"], roof=p["roof"], x0=x0, x1=x1, y0=main.y1, depth=depth,
                  deck_z=main.floor_z, roof_z=roof_z, railing=p["railing"],
                  column_style=column_style, column={**vocab.columns[column_style],
                                                     "width": _u(rng, vocab.columns[column_style]["width_m"])},
                  door_u=door_x)
    if p["layout"] == "wraparound":
        faces = main.faces()
        # the right side, or (a porch that may wrap either way) the left where the right is taken
        for side in ("right", "left") if p["wrap"] == "either" else ("right",):
            if not _face_blocks(faces[side], main, volumes, main.floor_z + 1.0):
                porch.wrap_side = side
                porch.wrap_y0, porch.wrap_y1 = main.y0 + 0.8, main.y1
                if side == "right":
                    porch.wrap_x, porch.x1 = main.x1, main.x1 + depth
                else:
                    porch.wrap_x, porch.x0 = main.x0, main.x0 - depth
                break
        else:
            porch.layout = "front"
    d.design.porch = porch


def _dormers(d: _Draft) -> None:
    """Stage 6: dormers along the main roof's front slope, where the roof is tall enough."""
    vocab, rng, main, design = d.vocab, d.rng, d.main, d.design
    dormer_style = d.choice["dormers"]
    shape = main.roof.shape
    if not (dormer_style != "none" and shape in ("gable", "hip", "mansard", "gambrel")
            and main.roof.ridge_axis == "x"):
        return
    ds = vocab.dormers[dormer_style]
    n_d = 1 + int(rng.integers(0, 3))
    dw = _u(rng, ds["width_m"])
    span_x = (main.x1 - main.x0) - 2.0 - (main.y1 - main.y0 if shape == "hip" else 0.0)
    n_d = max(0, min(n_d, int(span_x // (dw + 1.0))))
    setback = 0.35
    front_y = main.y1 - setback
    s = main.roof.overhang_m + setback
    z_surf = surface_z(main.roof, s, main)
    win_h_d = 0.9
    z_win0 = z_surf + 0.2
    wall_top = z_win0 + win_h_d + 0.25
    pd = _u(rng, ds["pitch_deg"])
    d_rise = (dw / 2 + 0.15) * math.tan(math.radians(pd)) if ds["roof"] == "gable" else 0.3
    if wall_top + d_rise + 0.3 < ridge_z(main):
        xs = [main.x0 + (main.x1 - main.x0) * (i + 1) / (n_d + 1) for i in range(n_d)]
        dstyle_w = {**vocab.windows.get("casement", d.wstyle), "mullions": 1, "transoms": 0,
                    "sill": False, "shutters": False, "bay": False}
        for cx in xs:
            dorm = Dormer(dormer_style, ds["roof"], cx, front_y, (main.y0 + main.y1) / 2, dw,
                          eave_z(main) - 0.1, wall_top, pd)
            dface = axis_face("front", cx - dw / 2, cx + dw / 2, dorm.back_y, front_y, 0.0, wall_top)
            dorm.window = Opening("window", "dormer", "dormer", dface, dw / 2, z_win0,
                                  dw - 0.5, win_h_d, dstyle_w)
            design.dormers.append(dorm)


def _chimney(d: _Draft) -> None:
    """Stage 7: a chimney near one end of the main ridge."""
    chimney_style, rng, main = d.choice["chimney"], d.rng, d.main
    if chimney_style == "none":
        return
    c = d.vocab.chimneys[chimney_style]
    cw, cd = _u(rng, c["width_m"]), _u(rng, c["depth_m"])
    end = 1 if rng.random() < 0.5 else -1
    if main.roof.ridge_axis == "x":
        cx = (main.x1 - cw / 2 - 0.6) if end > 0 else (main.x0 + cw / 2 + 0.6)
        cy = (rng.random() - 0.5) * 0.3 * (main.y1 - main.y0)
    else:
        cy = (main.y1 - cd / 2 - 0.6) if end > 0 else (main.y0 + cd / 2 + 0.6)
        cx = (rng.random() - 0.5) * 0.3 * (main.x1 - main.x0)
    top = ridge_z(main) + _u(rng, c["above_ridge_m"])
    d.design.chimneys.append(Chimney(chimney_style, cx, cy, cw, cd, main.top_z - 0.5, top,
                                     c["cap_m"], c["round"]))


def _balcony(d: _Draft) -> None:
    """Stage 8: a balcony in front of an upper window of the main front, which becomes a door."""
    balcony_style, rng, main, design, storey_h = d.choice["balcony"], d.rng, d.main, d.design, d.storey_h
    if balcony_style == "none" or main.storeys < 2:
        return
    b = d.vocab.balconies[balcony_style]
    ups = [o for o in design.openings if o.kind == "window" and o.host == "main"
           and o.face == d.main_front and o.z0 > main.floor_z + storey_h]   # by value (see _jetty)
    if not ups:
        return
    target = ups[len(ups) // 2]
    bw = min(_u(rng, b["width_m"]), target.width + 2.0)
    fz = main.floor_z + storey_h
    # the window behind the balcony becomes a glazed door down to the balcony floor
    target.kind, target.z0 = "window", fz + 0.05
    target.height = min(2.2, storey_h - 0.4)
    target.width = max(1.0, min(target.width, bw - 0.6))
    target.params = {**target.params, "sill": False, "shutters": False}
    design.balconies.append(Balcony(balcony_style, d.main_front, target.u, bw,
                                    _u(rng, b["depth_m"]), fz, b["slab_m"],
                                    b["railing_height_m"], b["balusters"]))


#: The jetty's top reaches this far (m) above the roof shell's underside, into the shell.
JETTY_SEAT_M = 0.03
#: The eave reaches this far (m) past a jetty's face.
JETTY_EAVE_M = 0.15
#: A jetty stands out at least this far (m), or is not built.
JETTY_MIN_PROJECTION_M = 0.3
#: Wall (m) kept between a window's head on a jetty's face and the jetty's top.
JETTY_WINDOW_HEAD_M = 0.12
#: The least height (m) a window on a jetty's face keeps.
JETTY_MIN_WINDOW_M = 1.0
#: Least run (m) of free front wall a jetty or loggia is built on.
MIN_RUN_M = 2.5


def _free_runs(face: Face, own: Volume, volumes: list[Volume], z: float,
               extra: list[tuple[float, float]] = ()) -> list[tuple[float, float]]:
    """u-intervals of ``face`` at height ``z`` that no other volume stands in front of."""
    return _intervals_minus(0.0, face.length, _face_blocks(face, own, volumes, z) + list(extra))


# Faces are compared by value below: each ``Volume.faces()`` call makes new Face objects, so the
# windows' faces are never the very object the sampler holds as the main front.
def _jetty(d: _Draft, rng: np.random.Generator, style: str) -> None:
    """Stage 9: the main volume's upper storeys stood out over the longest free run of one eave
    side (front or back: clear of wings, a balcony and the porch, whose roof would hide the
    overhang's underside); the upper windows of that run move out onto the jetty's face, kept
    under its top, and the eave over the run reaches past the face (the rest of the roof keeps
    its overhang: grown all round, an eave would run into towers and wings)."""
    main, design = d.main, d.design
    roof = main.roof
    if style == "none" or main.storeys < 2 or roof.shape not in ("gable", "hip") or roof.ridge_axis != "x":
        return
    j = d.vocab.jetties[style]
    p = _u(rng, j["projection_m"])
    zj = main.floor_z + main.storey_h
    faces = main.faces()
    best = None
    for side in ("front", "back"):
        face = faces[side]
        clear = [(bl.u - bl.width / 2 - 0.3, bl.u + bl.width / 2 + 0.3) for bl in design.balconies if bl.face == face]
        if side == "front" and design.porch is not None:
            # the porch's span in u (the front's u runs from x1 towards x0)
            clear.append((main.x1 - design.porch.x1 - 0.3, main.x1 - design.porch.x0 + 0.3))
        for r in _free_runs(face, main, design.volumes, zj + 0.5, clear):
            if r[1] - r[0] >= MIN_RUN_M and (best is None or r[1] - r[0] > best[1][1] - best[1][0]):
                best = (face, r)
    if best is None:
        return
    face, (a, b) = best
    slope = math.tan(math.radians(roof.pitch_deg))
    top_wall = wall_underside_z(main) + JETTY_SEAT_M
    upper = [o for o in design.openings if o.face == face and o.z0 >= zj and a <= o.u - o.width / 2
             and o.u + o.width / 2 <= b]
    # the face's top drops with the roof's underside: stand out no farther than leaves every
    # window there JETTY_MIN_WINDOW_M tall under it
    for o in upper:
        p = min(p, (top_wall - JETTY_WINDOW_HEAD_M - o.z0 - JETTY_MIN_WINDOW_M) / slope)
    if p < JETTY_MIN_PROJECTION_M:
        return
    top_front = top_wall - p * slope
    xa, xb = sorted((face.point(a, 0.0)[0], face.point(b, 0.0)[0]))
    material = "wall_alt" if d.wall["upper_alt"] else "wall"
    # an eave side's face lies on y = its origin's y and faces +y (front) or -y (back)
    design.jetties.append(Jetty(xa, xb, face.origin[1], p, zj, top_wall, top_front, j["beam_m"], material,
                                face.normal[1], eave_m=max(roof.overhang_m, p + JETTY_EAVE_M), volume=main))
    moved = Face(face.point(0.0, p), face.normal, face.length, face.z0, face.z1)
    for o in upper:
        o.face = moved
        o.height = min(o.height, top_front - JETTY_WINDOW_HEAD_M - o.z0)


def _loggia(d: _Draft, rng: np.random.Generator, style: str) -> None:
    """Stage 10: a loggia cut into the main front's top storey over a free run (clear of wings and
    balconies), replacing the windows there, with a glazed door in its back wall."""
    main, design, vocab = d.main, d.design, d.vocab
    if style == "none" or main.storeys < 2 or design.jetties:
        return
    lg = vocab.loggias[style]
    front = d.main_front
    k = main.storeys - 1
    fz = main.floor_z + k * main.storey_h
    # a porch roof below stays: the cut leaves its stub as a kerb across the loggia's mouth
    extra = [(bl.u - bl.width / 2 - 0.4, bl.u + bl.width / 2 + 0.4) for bl in design.balconies if bl.face == front]
    runs = [r for r in _free_runs(front, main, design.volumes, fz + 1.0, extra)
            if r[1] - r[0] >= MIN_RUN_M + 2 * EDGE_MARGIN_M]
    if not runs:
        return
    a, b = max(runs, key=lambda r: r[1] - r[0])
    w = min(_u(rng, lg["width_m"]), b - a - 2 * EDGE_MARGIN_M)
    uc = (a + b) / 2 + (b - a - w - 2 * EDGE_MARGIN_M) * (rng.random() - 0.5)
    depth = min(_u(rng, lg["depth_m"]), (main.y1 - main.y0) / 2 - 0.5)
    ceiling = min(fz + main.storey_h - 0.25, main.top_z - 0.3)
    x1, x0 = main.x1 - (uc - w / 2), main.x1 - (uc + w / 2)
    design.loggias.append(Loggia(style, x0, x1, main.y1, depth, fz, ceiling, lg["balusters"],
                                 lg["railing_height_m"]))
    design.openings = [o for o in design.openings
                       if not (o.face == front and o.z0 >= fz and o.u + o.width / 2 > uc - w / 2 - 0.3
                               and o.u - o.width / 2 < uc + w / 2 + 0.3)]
    back = Face((x1, main.y1 - depth), (0.0, 1.0), w, 0.0, main.top_z)
    door_w = min(w - 0.8, 1.8)
    params = {**d.wstyle, "mullions": 1, "transoms": 0, "sill": False, "shutters": False, "bay": False}
    design.openings.append(Opening("window", "loggia_door", "main", back, w / 2, fz + 0.05, door_w,
                                   min(2.2, ceiling - fz - 0.3), params))


def _carport(d: _Draft, rng: np.random.Generator, style: str) -> None:
    """Stage 11: a carport against a side wall of the main volume that no wing or wraparound
    porch takes, under the eave; ground-floor windows it would meet are left out."""
    main, design, vocab = d.main, d.design, d.vocab
    if style == "none":
        return
    c = vocab.carports[style]
    faces = main.faces()
    porch = design.porch
    sides = [("right", 1), ("left", -1)] if rng.random() < 0.5 else [("left", -1), ("right", 1)]
    for name, sign in sides:
        face = faces[name]
        if _face_blocks(face, main, design.volumes, 1.0) or (porch is not None and porch.wrap_side == name):
            continue
        length = min(_u(rng, c["length_m"]), main.y1 - main.y0 - 0.6)
        width = _u(rng, c["width_m"])
        height = min(_u(rng, c["height_m"]), eave_z(main) - c["roof_m"] - 0.15)
        if length < 3.0 or height < 2.1:
            return
        y1 = main.y1 - 0.3
        y0 = y1 - length
        x = main.x1 if sign > 0 else main.x0
        design.carports.append(Carport(style, sign, x, y0, y1, width, height, c["roof_m"], c["post_m"],
                                       c["back_wall"]))
        lo, hi = sorted((y - face.origin[1]) * face.tangent[1] for y in (y0, y1))   # as _face_blocks does
        design.openings = [o for o in design.openings
                           if not (o.face == face and o.z0 + o.height > height - 0.1 and o.z0 < height + c["roof_m"]
                                   and o.u + o.width / 2 > lo - 0.2 and o.u - o.width / 2 < hi + 0.2)]
        return


def _complex_parts(d: _Draft, seed: int, batch: int, number: int) -> None:
    """Stages 9-11, the complex batches' parts (jetty, loggia, carport), on a stream of their own so
    that every earlier draw, and every batch without them, stays as it was."""
    rng = rng_for(seed, "complex", batch, number)
    picks = {what: _deck_choice(seed, batch, what, number, d.style[what])
             for what in ("jetties", "loggias", "carports")}
    d.choice.update({"jetty": picks["jetties"], "loggia": picks["loggias"], "carport": picks["carports"]})
    _jetty(d, rng, picks["jetties"])
    _loggia(d, rng, picks["loggias"])
    _carport(d, rng, picks["carports"])


def sample_design(vocab: Vocabulary, batch: int, number: int, seed: int = 0) -> HouseDesign:
    """The design of geometry ``number`` (1-50) of ``batch`` (1-12) for dataset ``seed``.

    The stages run in a fixed order on one random stream, so each draws what it drew when they
    were one function: choices, sizes, volumes, openings, porch, dormers, chimney, balcony; then
    the complex parts on their own stream.
    """
    style = vocab.batches[batch]
    gseed = derive_seed(seed, "geometry", batch, number)
    rng = np.random.Generator(np.random.PCG64(gseed))
    d = _choose(vocab, style, rng, seed, batch, number)
    _size(d)
    _volumes(d, batch, number, gseed)
    _openings(d)
    _porch(d)
    _dormers(d)
    _chimney(d)
    _balcony(d)
    _complex_parts(d, seed, batch, number)
    d.design.style = {**d.choice, "storeys": d.storeys}
    return d.design
