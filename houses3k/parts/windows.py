"""Windows as solid geometry: a recess cut into the wall, then a frame, a pane and glazing bars
inserted into it, a sill and shutters on the wall, or a bay that stands out of the wall with its
own base and roof. Local face coordinates (u along the wall, d outward, z up), metres."""
from __future__ import annotations

from houses3k.mesh.assembly import Assembly
from houses3k.mesh.solids import Face
from houses3k.model.design import Opening

#: The frame reaches this far (m) into the wall around the recess. Its sides laid exactly on the
#: recess's sides would be a face-to-face contact, which boolean engines may leave as a zero-width
#: gap (manifold3d 3.5 did on the 45-degree facets of towers, 4.0 did not).
CONTACT_M = 0.01


def _glazing(asm: Assembly, f: Face, u0: float, u1: float, z0: float, z1: float, recess: float,
             frame: float, mullions: int, transoms: int) -> None:
    """Frame, pane and bars filling the recessed opening [u0, u1] x [z0, z1]."""
    c = CONTACT_M
    ring = (f.box(u0 - c, u1 + c, -recess - 0.03, -0.02, z0 - c, z1 + c)
            - f.box(u0 + frame, u1 - frame, -recess - 0.1, 0.1, z0 + frame, z1 - frame))
    asm.insert(ring, "frame")
    asm.insert(f.box(u0 + frame - 0.01, u1 - frame + 0.01, -recess - 0.03, -recess + 0.02,
                     z0 + frame - 0.01, z1 - frame + 0.01), "glass")
    bar = min(0.045, frame * 0.6)
    iu0, iu1, iz0, iz1 = u0 + frame, u1 - frame, z0 + frame, z1 - frame
    for i in range(1, mullions + 1):
        uc = iu0 + (iu1 - iu0) * i / (mullions + 1)
        asm.insert(f.box(uc - bar / 2, uc + bar / 2, -recess - 0.01, -0.04, iz0 - 0.005, iz1 + 0.005), "frame")
    for j in range(1, transoms + 1):
        zc = iz0 + (iz1 - iz0) * j / (transoms + 1)
        asm.insert(f.box(iu0 - 0.005, iu1 + 0.005, -recess - 0.01, -0.04, zc - bar / 2, zc + bar / 2), "frame")


def add_window(asm: Assembly, o: Opening) -> None:
    f, p = o.face, o.params
    u0, u1 = o.u - o.width / 2, o.u + o.width / 2
    z0, z1 = o.z0, o.z0 + o.height
    recess, frame = p["recess_m"], p["frame_m"]
    if o.kind == "bay":
        _add_bay(asm, o)
        return
    asm.cut(f.box(u0, u1, -recess, 0.05, z0, z1), "wall")
    _glazing(asm, f, u0, u1, z0, z1, recess, frame, p["mullions"], p["transoms"])
    if p["sill"]:
        asm.insert(f.box(u0 - 0.06, u1 + 0.06, -recess - 0.02, 0.07, z0 - 0.07, z0 + 0.02), "sill")
    if p["shutters"]:
        sw = o.width * 0.5
        asm.insert(f.box(u0 - 0.05 - sw, u0 - 0.05, -0.02, 0.035, z0, z1), "shutter")
        asm.insert(f.box(u1 + 0.05, u1 + 0.05 + sw, -0.02, 0.035, z0, z1), "shutter")


def _add_bay(asm: Assembly, o: Opening) -> None:
    """A box bay standing on the ground in front of the wall, glazed on its front, with a roof."""
    f, p = o.face, o.params
    depth = 0.65
    u0, u1 = o.u - o.width / 2 - 0.2, o.u + o.width / 2 + 0.2
    top = o.z0 + o.height + 0.25
    asm.add(f.box(u0, u1, -0.2, depth, 0.0, top), "wall")
    # a low hipped cap from the wall out over the bay
    asm.add(f.hull([(u0 - 0.12, -0.2, top - 0.02), (u1 + 0.12, -0.2, top - 0.02),
                    (u0 - 0.12, depth + 0.12, top - 0.02), (u1 + 0.12, depth + 0.12, top - 0.02),
                    (u0 - 0.12, depth + 0.12, top + 0.1), (u1 + 0.12, depth + 0.12, top + 0.1),
                    (u0 + 0.2, -0.2, top + 0.55), (u1 - 0.2, -0.2, top + 0.55)]), "roof")
    front = Face(f.point(0.0, depth), f.normal, f.length)
    wu0, wu1 = o.u - o.width / 2, o.u + o.width / 2
    recess = p["recess_m"]
    asm.cut(front.box(wu0, wu1, -recess, 0.05, o.z0, o.z0 + o.height), "wall")
    _glazing(asm, front, wu0, wu1, o.z0, o.z0 + o.height, recess, p["frame_m"],
             max(2, p["mullions"]), p["transoms"])
    asm.insert(front.box(wu0 - 0.06, wu1 + 0.06, -recess - 0.02, 0.07, o.z0 - 0.07, o.z0 + 0.02), "sill")
