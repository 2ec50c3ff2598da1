"""Wavefront OBJ + MTL + the texture atlas as JPEG (loads in trimesh and Blender with textures)."""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image

from groundwork.atomic import write_bytes, write_text
from houses3k.model.house import House
from houses3k.model.materials import MATERIALS

# The atlas is fine noise at 50 texels/m: PNG even at zlib level 1 cost more than painting it
# and wrote three times the bytes. Quality 95 without chroma subsampling keeps one-texel
# mortar joints their colour.
JPEG_QUALITY = 95


def texture_name(stem: str) -> str:
    return f"{stem}_albedo.jpg"


def encode_texture(image: np.ndarray) -> bytes:
    """(H, W, 3) uint8 sRGB atlas -> the bytes of its texture file."""
    buf = io.BytesIO()
    Image.fromarray(image).save(buf, format="JPEG", quality=JPEG_QUALITY, subsampling=0)
    return buf.getvalue()


def corner_uvs(house: House) -> tuple[np.ndarray, np.ndarray]:
    """Unique texture coordinates and each corner's index into them: a vertex has one UV per
    chart it belongs to. Returns (T, 2) uvs and (F, 3) indices."""
    g = house.geometry
    chart = house.face_chart
    n_charts = int(chart.max()) + 1
    key = g.faces * n_charts + chart[:, None]
    uniq, first, inverse = np.unique(key.reshape(-1), return_index=True, return_inverse=True)
    uv = house.uv.reshape(-1, 2)[first]
    return uv, inverse.reshape(-1, 3)


def obj_text(house: House, stem: str) -> str:
    g = house.geometry
    uv, uv_idx = corner_uvs(house)
    out = [f"# Houses3K {house.id} (generator {house.meta['generator_version']}); metres, Z up\n",
           f"mtllib {stem}.mtl\n", f"o {house.id}\n"]
    out.append(("v %.6f %.6f %.6f\n" * len(g.vertices)) % tuple(g.vertices.ravel().tolist()))
    out.append(("vt %.6f %.6f\n" * len(uv)) % tuple(uv.ravel().tolist()))
    f = np.stack([g.faces + 1, uv_idx + 1], axis=2).reshape(len(g.faces), 6)
    mats = g.face_material
    starts = np.flatnonzero(np.r_[True, mats[1:] != mats[:-1]])
    ends = np.r_[starts[1:], len(mats)]
    for s, e in zip(starts.tolist(), ends.tolist(), strict=False):
        out.append(f"usemtl {MATERIALS[mats[s]]}\n")
        out.append(("f %d/%d %d/%d %d/%d\n" * (e - s)) % tuple(f[s:e].ravel().tolist()))
    return "".join(out)


def mtl_text(house: House, stem: str) -> str:
    used = sorted(set(int(m) for m in np.unique(house.geometry.face_material)))
    out = [f"# Houses3K {house.id} materials\n"]
    for mi in used:
        name = MATERIALS[mi]
        spec = "0.6 0.6 0.6" if name == "glass" else "0.0 0.0 0.0"
        out.append(f"newmtl {name}\nKa 1.0 1.0 1.0\nKd 1.0 1.0 1.0\nKs {spec}\nd 1.0\nillum 2\n"
                   f"map_Kd {texture_name(stem)}\n\n")
    return "".join(out)


def write_obj(house: House, directory: Path, stem: str, texture: bytes | None = None) -> list[Path]:
    """Write ``stem.obj``, ``stem.mtl`` and the atlas image into ``directory``."""
    directory.mkdir(parents=True, exist_ok=True)
    tex = directory / texture_name(stem)
    write_bytes(tex, texture if texture is not None else encode_texture(house.texture))
    write_text(directory / f"{stem}.mtl", mtl_text(house, stem))
    write_text(directory / f"{stem}.obj", obj_text(house, stem))
    return [directory / f"{stem}.obj", directory / f"{stem}.mtl", tex]


def read_obj(path: str | Path):
    """Read an OBJ written by :func:`write_obj`: (vertices (V, 3) m, faces (F, 3), uv (F, 3, 2),
    texture (H, W, 3) uint8 or None, face material index (F,)). Raises ``ValueError`` naming the
    file on anything it cannot read."""
    path = Path(path)
    verts, uvs, faces, mats = [], [], [], []
    current = 0
    tex_name = None
    lookup = {name: i for i, name in enumerate(MATERIALS)}
    try:
        for line in path.read_text().splitlines():
            if line.startswith("v "):
                verts.append(line[2:])
            elif line.startswith("vt "):
                uvs.append(line[3:])
            elif line.startswith("f "):
                faces.append(line[2:].replace("/", " "))
                mats.append(current)
            elif line.startswith("usemtl "):
                current = lookup.get(line[7:].strip(), 0)
            elif line.startswith("mtllib "):
                mtl = path.parent / line[7:].strip()
                for m in mtl.read_text().splitlines() if mtl.exists() else []:
                    if m.startswith("map_Kd "):
                        tex_name = m[7:].strip()
        v = np.array(" ".join(verts).split(), dtype=np.float64).reshape(-1, 3)
        t = np.array(" ".join(uvs).split(), dtype=np.float64).reshape(-1, 2)
        f = np.array(" ".join(faces).split(), dtype=np.int64).reshape(-1, 6) - 1
    except (ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a readable OBJ ({exc})") from None
    if not len(f) or f[:, 0::2].max() >= len(v) or (len(t) and f[:, 1::2].max() >= len(t)):
        raise ValueError(f"{path}: faces refer to missing vertices (truncated file?)")
    texture = None
    if tex_name and (path.parent / tex_name).exists():
        texture = np.asarray(Image.open(path.parent / tex_name).convert("RGB"))
    uv = t[f[:, 1::2]] if len(t) else None
    return v, f[:, 0::2], uv, texture, np.asarray(mats, dtype=np.int64)
