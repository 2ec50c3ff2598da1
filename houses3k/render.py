"""A CPU renderer on Embree ray casting (``open3d.t.geometry.RaycastingScene``), or on a
z-buffer rasteriser (:mod:`houses3k.raster`) that finds the same hits faster for small views.

One ray per pixel centre (optional supersampling), pinhole intrinsics, poses as camera-to-world
matrices in the OpenCV convention (x right, y down, z forward). Outputs: RGB (uint8), planar
z-depth (float32, in scene units; ``inf`` where a ray hits nothing), and on request normals,
material ids (-1 for background, -2 for the ground) and a house mask. Shading: bilinear texture
lookup at the hit's barycentric UVs, Lambertian sun plus sky ambient, an optional grass ground
at z = 0 and a plain sky. Many poses render in one call.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numba import njit

SKY_RGB = np.array([0.72, 0.80, 0.90], dtype=np.float32)


@dataclass(frozen=True)
class Camera:
    """Pinhole intrinsics in pixels. Default: the paper's 640x480, fx = fy = 320 (90 degree
    horizontal field of view), principal point at the image centre."""

    width: int = 640
    height: int = 480
    fx: float = 320.0
    fy: float = 320.0
    cx: float = 320.0
    cy: float = 240.0

    def resized(self, width: int, height: int) -> "Camera":
        """The same field of view at another resolution."""
        sx, sy = width / self.width, height / self.height
        return replace(self, width=width, height=height, fx=self.fx * sx, fy=self.fy * sy,
                       cx=self.cx * sx, cy=self.cy * sy)

    @property
    def hfov_deg(self) -> float:
        return math.degrees(2 * math.atan(self.width / (2 * self.fx)))


def look_at(eye, target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(4, 4) camera-to-world matrix of a camera at ``eye`` looking at ``target``."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = _cross3(z, up)
    if np.linalg.norm(x) < 1e-9:   # looking straight up or down
        x = _cross3(z, np.array([0.0, 1.0, 0.0]))
    x /= np.linalg.norm(x)
    y = _cross3(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, z, eye
    return m


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """np.cross of two 3-vectors, term for term, without its general-case overhead (a tenth of
    an env step's Python time)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def orbit_position(azimuth_deg, elevation_deg, distance, target=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Camera position on the Scan-RL orbit: x = d cos(el) sin(az), y = d cos(el) cos(az),
    z = d sin(el), around ``target``; angles in degrees, distance in scene units."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    off = np.stack([np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.sin(el)], axis=-1)
    return np.asarray(target, dtype=np.float64) + np.asarray(distance, dtype=np.float64)[..., None] * off


def orbit_pose(azimuth_deg: float, elevation_deg: float, distance: float,
               target=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(4, 4) camera-to-world pose on the orbit, looking at ``target``."""
    return look_at(orbit_position(azimuth_deg, elevation_deg, distance, target), target)


def _grass(rng: np.random.Generator, size: int = 512) -> np.ndarray:
    assert size & (size - 1) == 0, "the grass tile wraps by masking: its size is a power of two"
    from PIL import Image

    base = np.array([0.29, 0.42, 0.18], dtype=np.float32)
    out = np.zeros((size, size), dtype=np.float32)
    for cell, amp in ((2, 0.18), (8, 0.12), (32, 0.1), (128, 0.08)):
        g = rng.random((size // cell + 2, size // cell + 2), dtype=np.float32)
        out += amp * (np.asarray(Image.fromarray(g, "F").resize((size, size), Image.BICUBIC)) - 0.5)
    return np.clip(base[None, None, :] * (1 + 2.2 * out[..., None]), 0, 1)


class Scene:
    """A textured triangle mesh (and optional ground) ready to render.

    ``vertices`` (V, 3), ``faces`` (F, 3), ``uv`` (F, 3, 2) per-corner texture coordinates,
    ``texture`` (H, W, 3) uint8 (or None for plain grey), ``face_material`` (F,) ints.
    ``ground_size`` > 0 adds a grass square of that half-width at z = 0.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, uv: np.ndarray | None = None,
                 texture: np.ndarray | None = None, face_material: np.ndarray | None = None,
                 ground_size: float = 0.0, sun_dir=(0.45, -0.35, 0.82), ambient: float = 0.45,
                 seed: int = 0):
        import open3d as o3d

        self.vertices = np.asarray(vertices, dtype=np.float32)
        self.faces = np.asarray(faces, dtype=np.uint32)
        self.uv = None if uv is None else np.ascontiguousarray(uv, dtype=np.float32)
        # kept as uint8 and scaled per lookup: 4x less memory for the random texel reads to miss in
        self.texture = None if texture is None else np.ascontiguousarray(texture, dtype=np.uint8)
        self.face_material = (np.zeros(len(self.faces), dtype=np.int32) if face_material is None
                              else np.asarray(face_material, dtype=np.int32))
        tri = self.vertices[self.faces].astype(np.float64)
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        self.normals = np.ascontiguousarray(n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30),
                                            dtype=np.float32)
        sun = np.asarray(sun_dir, dtype=np.float32)
        self.sun = sun / np.linalg.norm(sun)
        self.ambient = float(ambient)
        # rays that miss the house's bounding box (most of an orbit view: sky and open ground)
        # skip Embree, whose per-ray cost on a miss is a third of a hit's. The box is grown by
        # a hair so that no ray that Embree would hit is culled by rounding.
        lo, hi = self.vertices.min(axis=0).astype(np.float64), self.vertices.max(axis=0).astype(np.float64)
        pad = 1e-4 * float(np.max(hi - lo)) + 1e-6
        self._box = np.stack([lo - pad, hi + pad])
        from houses3k.raster import closed_outward

        self._closed = closed_outward(self.vertices, self.faces)   # back faces can be culled
        self._scene = o3d.t.geometry.RaycastingScene()
        self._house_id = self._scene.add_triangles(o3d.core.Tensor(self.vertices),
                                                   o3d.core.Tensor(self.faces))
        self.ground_size = float(ground_size)
        self._ground_id = None
        self._ground_lut: tuple[np.ndarray, np.ndarray] | None = None   # grass texel -> (RGB, luma), made on first use
        if ground_size > 0:
            # the ground is intersected analytically, not by Embree: two triangles spanning the
            # whole scene sit in every ray's path through the BVH and cost 40% of the cast. The
            # house stands on z = 0, so a downward ray that hits it does so before the ground.
            self._ground_id = self._house_id + 1
            self._grass = _grass(np.random.Generator(np.random.PCG64(seed)))

    @classmethod
    def from_house(cls, house, scale: float = 1.0, ground: bool = False, flat_grey: bool = False,
                   **kw) -> "Scene":
        """Scene of a :class:`houses3k.house.House`, positions multiplied by ``scale``."""
        g = house.geometry
        size = float(np.abs(g.bounds[:, :2]).max()) * scale * 6 if ground else 0.0
        return cls(g.vertices * scale, g.faces, house.uv, None if flat_grey else house.texture,
                   g.face_material, ground_size=size, **kw)

    def rays(self, poses: np.ndarray, camera: Camera, supersample: int = 1) -> np.ndarray:
        """(N, H*s, W*s, 6) float32 rays whose t is the planar depth (direction z = 1 in the
        camera frame)."""
        poses = np.ascontiguousarray(np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4))
        s = int(supersample)
        out = np.empty((len(poses), camera.height * s, camera.width * s, 6), dtype=np.float32)
        _rays_kernel(poses, float(camera.fx), float(camera.fy), float(camera.cx), float(camera.cy), s, out)
        return out

    def cast(self, rays: np.ndarray, nthreads: int = 0) -> dict[str, np.ndarray]:
        """Raw hits of (N, 6) rays: t (planar depth, ``inf`` on a miss), geometry id and
        primitive id (0xFFFFFFFF on a miss), barycentric uv; ``nthreads`` 0 uses all cores."""
        rays = np.ascontiguousarray(rays, dtype=np.float32).reshape(1, 1, -1, 6)
        keep = np.empty(rays.shape[2], dtype=np.int64)
        m = int(_box_hits(rays, self._box, np.array([[0, 1, 0, rays.shape[2]]], dtype=np.int64), 0, keep))
        return self._cast_kept(rays.reshape(-1, 6), keep[:m], nthreads)

    def _cast_kept(self, rays: np.ndarray, keep: np.ndarray, nthreads: int) -> dict[str, np.ndarray]:
        """:meth:`cast` of (N, 6) ``rays`` of which only those at indices ``keep`` can hit the
        house; the rest are misses, or the ground."""
        import open3d as o3d

        n = len(rays)
        hit = {"t_hit": np.full(n, np.inf, dtype=np.float32),
               "geometry_ids": np.full(n, _MISS, dtype=np.uint32),
               "primitive_ids": np.full(n, _MISS, dtype=np.uint32),
               "primitive_uvs": np.zeros((n, 2), dtype=np.float32)}
        if len(keep):
            sub = rays if len(keep) == n else rays[keep]
            res = self._scene.cast_rays(o3d.core.Tensor(sub), nthreads=nthreads)
            _scatter_hits(keep, res["t_hit"].numpy(), res["geometry_ids"].numpy(),
                          res["primitive_ids"].numpy(), res["primitive_uvs"].numpy(), hit["t_hit"],
                          hit["geometry_ids"], hit["primitive_ids"], hit["primitive_uvs"])
        return self._add_ground(rays, hit)

    def _candidates(self, poses: np.ndarray, rays: np.ndarray, camera: Camera, supersample: int,
                    offset: int) -> np.ndarray:
        """Flat indices (plus ``offset``) of the (N, H, W, 6) ``rays`` of ``poses`` that meet
        the house's box. Only the pixels inside the box's projected bounding rectangle are
        tested: the rest cannot meet it."""
        n, h, w = rays.shape[:3]
        windows = np.empty((n, 4), dtype=np.int64)
        _box_windows(poses, float(camera.fx), float(camera.fy), float(camera.cx), float(camera.cy),
                     int(supersample), h, w, self._box, windows)
        keep = np.empty(int(((windows[:, 1] - windows[:, 0]) * (windows[:, 3] - windows[:, 2])).sum()),
                        dtype=np.int64)
        return keep[:int(_box_hits(rays, self._box, windows, offset, keep))]

    def render(self, poses: np.ndarray, camera: Camera = Camera(), supersample: int = 1,
               outputs: tuple[str, ...] = ("rgb", "depth"), nthreads: int = 0,
               engine: str = "embree") -> dict[str, np.ndarray]:
        """Render one (4, 4) pose or a stack (N, 4, 4): each output has a leading N axis.

        ``rgb`` (N, H, W, 3) uint8; ``gray`` (N, H, W) uint8 luma (ITU-R 601) of that RGB;
        ``depth`` (N, H, W) float32 planar depth of the house and
        ground (``inf`` on a miss); ``normals`` (N, H, W, 3); ``material`` (N, H, W) int32;
        ``mask`` (N, H, W) bool, true on the house. ``engine`` finds the house's hits:
        "embree" casts rays, "raster" rasterises the triangles (:mod:`houses3k.raster`; the same
        hits up to float rounding, several times faster for small views, and falling back to
        rays when a vertex is behind the camera).
        """
        return self.render_multi(poses, [(camera, outputs, supersample)], nthreads, engine)[0]

    def render_multi(self, poses: np.ndarray, specs: list[tuple[Camera, tuple[str, ...], int]],
                     nthreads: int = 0, engine: str = "embree") -> list[dict[str, np.ndarray]]:
        """Several cameras (``specs`` of (camera, outputs, supersample)) at every pose, all rays
        in one Embree launch (or each view rasterised); one output dict per spec, as
        :meth:`render` returns."""
        if engine not in ("embree", "raster"):
            raise ValueError(f"engine must be 'embree' or 'raster', got {engine!r}")
        poses = np.ascontiguousarray(np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4))
        all_rays = [self.rays(poses, cam, ss) for cam, _, ss in specs]
        hits = [self._raster_hits(poses, rays, cam, ss) for (cam, _, ss), rays in zip(specs, all_rays)] \
            if engine == "raster" else [None]
        if any(h is None for h in hits):
            keep, off = [], 0
            for (cam, _, ss), rays in zip(specs, all_rays):
                keep.append(self._candidates(poses, rays, cam, ss, off))
                off += rays.shape[0] * rays.shape[1] * rays.shape[2]
            flat = all_rays[0].reshape(-1, 6) if len(specs) == 1 else np.concatenate([r.reshape(-1, 6) for r in all_rays])
            hit = self._cast_kept(flat, np.concatenate(keep) if len(keep) > 1 else keep[0], nthreads)
            hits, off = [], 0
            for rays in all_rays:
                n = rays.shape[0] * rays.shape[1] * rays.shape[2]
                hits.append({k: v[off:off + n] for k, v in hit.items()})
                off += n
        out = []
        for (cam, outputs, ss), rays, hit in zip(specs, all_rays, hits):
            part = {k: v.reshape(rays.shape[:3] + v.shape[1:]) for k, v in hit.items()}
            out.append(self._shade(rays, part, outputs, ss))
        return out

    def _raster_hits(self, poses: np.ndarray, rays: np.ndarray, camera: Camera,
                     supersample: int) -> dict[str, np.ndarray] | None:
        """:meth:`cast`'s hits of the (N, H, W, 6) ``rays`` of ``poses``, found by
        rasterising; None when a pose cannot be rasterised."""
        from houses3k.raster import rasterize

        n, h, w = rays.shape[:3]
        t = np.empty((n, h, w), dtype=np.float32)
        prim = np.empty((n, h, w), dtype=np.uint32)
        bary = np.empty((n, h, w, 2), dtype=np.float32)
        for i in range(n):
            if not rasterize(self.vertices, self.faces, poses[i], camera.fx, camera.fy, camera.cx, camera.cy,
                             supersample, t[i], prim[i], bary[i], self._closed):
                return None
        hit = {"t_hit": t.reshape(-1), "primitive_ids": prim.reshape(-1), "primitive_uvs": bary.reshape(-1, 2),
               "geometry_ids": np.where(prim.reshape(-1) == _MISS, _MISS, np.uint32(self._house_id)).astype(np.uint32)}
        return self._add_ground(rays.reshape(-1, 6), hit)

    def _add_ground(self, rays: np.ndarray, hit: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Set the ground's hits among the (N, 6) ``rays`` that missed the house, in place."""
        if self._ground_id is not None:
            _ground_hits(rays, hit["t_hit"], hit["geometry_ids"], np.float32(self.ground_size),
                         np.uint32(self._ground_id))
        return hit

    def _shade(self, rays: np.ndarray, hit: dict[str, np.ndarray], outputs: tuple[str, ...],
               supersample: int) -> dict[str, np.ndarray]:
        if supersample == 1 and "normals" not in outputs and ("rgb" in outputs or "gray" in outputs):
            return self._shade_one_sample(rays, hit, outputs)
        gid, prim, bary, t = hit["geometry_ids"], hit["primitive_ids"], hit["primitive_uvs"], hit["t_hit"]
        on_house = gid == self._house_id
        on_ground = (gid == self._ground_id) if self._ground_id is not None else np.zeros_like(on_house)
        out: dict[str, np.ndarray] = {}
        if "rgb" in outputs or "normals" in outputs or "gray" in outputs:
            shape = t.shape
            rgb = np.empty(shape + (3,), dtype=np.float32)
            want_normals = "normals" in outputs
            # the normals buffer is only full size when asked for: at 2x supersampling it
            # and its pooling cost as much as the colour
            nrm = np.zeros(shape + (3,) if want_normals else (1, 3), dtype=np.float32)
            tex = self.texture if self.texture is not None and self.uv is not None else _NO_TEXTURE
            uv = self.uv if self.uv is not None else _NO_UV
            grass = self._grass if self._ground_id is not None else _NO_GRASS
            _shade_kernel(gid.reshape(-1), prim.reshape(-1), bary.reshape(-1, 2), t.reshape(-1),
                          rays.reshape(-1, 6), np.int64(self._house_id),
                          np.int64(-1 if self._ground_id is None else self._ground_id),
                          self.normals, uv, tex, grass, self.sun, np.float32(self.ambient),
                          np.float32(self.ground_size / 40 if self.ground_size else 1.0), SKY_RGB,
                          rgb.reshape(-1, 3), nrm.reshape(-1, 3), want_normals)
            n, h, w = shape
            ss = supersample
            out["rgb"] = np.empty((n, h // ss, w // ss, 3), dtype=np.uint8)
            _pool_to_uint8(rgb, ss, out["rgb"])
            if "gray" in outputs:
                out["gray"] = np.empty((n, h // ss, w // ss), dtype=np.uint8)
                _luma(out["rgb"], out["gray"])
            if want_normals:
                out["normals"] = _pool(nrm, ss) if ss > 1 else nrm
        s = supersample
        if "depth" in outputs:
            d = np.where(on_house | on_ground, t, np.inf).astype(np.float32)
            out["depth"] = d[:, ::s, ::s] if s > 1 else d
        if "material" in outputs:
            mat = np.full(t.shape, -1, dtype=np.int32)
            mat[on_house] = self.face_material[prim[on_house].astype(np.int64)]
            mat[on_ground] = -2
            out["material"] = mat[:, ::s, ::s] if s > 1 else mat
        if "mask" in outputs:
            out["mask"] = on_house[:, ::s, ::s] if s > 1 else on_house
        return out

    def _shade_one_sample(self, rays: np.ndarray, hit: dict[str, np.ndarray],
                          outputs: tuple[str, ...]) -> dict[str, np.ndarray]:
        """:meth:`_shade` without supersampling: colour, luma, depth and mask in one pass,
        straight to their output types (the env's hot path)."""
        gid, t = hit["geometry_ids"], hit["t_hit"]
        shape = t.shape
        if self._ground_id is not None and self._ground_lut is None:
            self._ground_lut = (np.empty(self._grass.shape, dtype=np.uint8), np.empty(self._grass.shape[:2], dtype=np.uint8))
            _ground_colours(self._grass, self.sun, np.float32(self.ambient), *self._ground_lut)
        ground_rgb, ground_gray = self._ground_lut or _NO_GROUND_LUT
        want_rgb = "rgb" in outputs
        rgb = np.empty(shape + (3,) if want_rgb else (1, 3), dtype=np.uint8)
        gray = np.empty(shape, dtype=np.uint8)
        depth = np.empty(shape, dtype=np.float32)
        mask = np.empty(shape, dtype=np.bool_)
        _shade_one_sample(gid.reshape(-1), hit["primitive_ids"].reshape(-1), hit["primitive_uvs"].reshape(-1, 2),
                          t.reshape(-1), rays.reshape(-1, 6), np.int64(self._house_id),
                          np.int64(-1 if self._ground_id is None else self._ground_id), self.normals,
                          self.uv if self.uv is not None else _NO_UV,
                          self.texture if self.texture is not None and self.uv is not None else _NO_TEXTURE,
                          ground_rgb, ground_gray, np.float32(self.ground_size / 40 if self.ground_size else 1.0),
                          self.sun, np.float32(self.ambient), SKY_RGB, want_rgb, rgb.reshape(-1, 3),
                          gray.reshape(-1), depth.reshape(-1), mask.reshape(-1))
        out = {"gray": gray, "depth": depth, "mask": mask}
        if want_rgb:
            out["rgb"] = rgb
        if "material" in outputs:
            mat = np.full(shape, -1, dtype=np.int32)
            mat[mask] = self.face_material[hit["primitive_ids"][mask].astype(np.int64)]
            mat[np.isfinite(depth) & ~mask] = -2
            out["material"] = mat
        return {k: out[k] for k in outputs if k in out}


_NO_TEXTURE = np.zeros((1, 1, 3), dtype=np.uint8)
_NO_GROUND_LUT = (np.zeros((1, 1, 3), dtype=np.uint8), np.zeros((1, 1), dtype=np.uint8))
_NO_GRASS = np.zeros((1, 1, 3), dtype=np.float32)
_NO_UV = np.zeros((1, 3, 2), dtype=np.float32)


# texel byte -> float32 byte / 255, exactly as dividing gives it; a lookup is 12 divisions
# fewer a pixel
_BYTE_TO_UNIT = np.arange(256, dtype=np.float32) / np.float32(255.0)


@njit(cache=True, nogil=True, inline="always")
def _house_rgb(f, b1, b2, normals, uv, tex, sun, ambient, textured):
    """Colour of a house hit on face ``f`` at barycentrics (``b1``, ``b2``): texture at its UV
    (bilinear), Lambert sun + ambient."""
    b0 = 1.0 - b1 - b2
    lam = normals[f, 0] * sun[0] + normals[f, 1] * sun[1] + normals[f, 2] * sun[2]
    shade = ambient + (1.0 - ambient) * (lam if lam > 0.0 else 0.0)
    if not textured:
        return 0.7 * shade, 0.7 * shade, 0.7 * shade
    H, W = tex.shape[0], tex.shape[1]
    u = b0 * uv[f, 0, 0] + b1 * uv[f, 1, 0] + b2 * uv[f, 2, 0]
    v = b0 * uv[f, 0, 1] + b1 * uv[f, 1, 1] + b2 * uv[f, 2, 1]
    x = min(max(u * W - 0.5, 0.0), W - 1.001)
    y = min(max((1.0 - v) * H - 0.5, 0.0), H - 1.001)
    x0, y0 = int(x), int(y)
    fx, fy = x - x0, y - y0
    out = [0.0, 0.0, 0.0]
    for c in range(3):
        t00 = _BYTE_TO_UNIT[tex[y0, x0, c]]
        t01 = _BYTE_TO_UNIT[tex[y0, x0 + 1, c]]
        t10 = _BYTE_TO_UNIT[tex[y0 + 1, x0, c]]
        t11 = _BYTE_TO_UNIT[tex[y0 + 1, x0 + 1, c]]
        top = t00 * (1 - fx) + t01 * fx
        bot = t10 * (1 - fx) + t11 * fx
        out[c] = (top * (1 - fy) + bot * fy) * shade
    return out[0], out[1], out[2]


@njit(cache=True, nogil=True, inline="always")
def _ground_cell(rays, t, i, grass_tile, gs):
    """Grass texel (row, column) under ground hit ``i``; ``gs`` a power of two, so the wrap
    (a floor modulo, also of negative cells) is a mask."""
    px = rays[i, 0] + rays[i, 3] * t[i]
    py = rays[i, 1] + rays[i, 4] * t[i]
    return int(math.floor(py / grass_tile * gs)) & (gs - 1), int(math.floor(px / grass_tile * gs)) & (gs - 1)


@njit(cache=True, nogil=True, inline="always")
def _ground_shade(sun, ambient):
    return ambient + (1.0 - ambient) * sun[2]


@njit(cache=True, nogil=True, inline="always")
def _to_uint8(v):
    """A colour in [0, 1] (float64) to uint8, rounded: what pooling a pixel's samples ends with."""
    v = 0.0 if v < 0.0 else (1.0 if v > 1.0 else v)
    return np.uint8(v * 255.0 + 0.5)


@njit(cache=True, nogil=True, inline="always")
def _luma_px(r, g, b):
    """ITU-R 601 luma of one uint8 RGB pixel, rounded."""
    y = np.float32(r) * np.float32(0.299) + np.float32(g) * np.float32(0.587) + np.float32(b) * np.float32(0.114)
    return np.uint8(y + np.float32(0.5))


@njit(cache=True, nogil=True)
def _shade_kernel(gid, prim, bary, t, rays, house_id, ground_id, normals, uv, tex, grass, sun, ambient,
                  grass_tile, sky, rgb, nrm, want_normals):
    """Per pixel (float RGB, for pooling supersamples): texture at the hit's barycentric UV
    (bilinear), Lambert sun + ambient; grass on the ground; sky elsewhere."""
    textured = tex.shape[0] > 1
    gs = grass.shape[0]
    for i in range(gid.shape[0]):
        g = gid[i]
        if g == house_id:
            f = prim[i]
            if want_normals:
                nrm[i, 0], nrm[i, 1], nrm[i, 2] = normals[f, 0], normals[f, 1], normals[f, 2]
            rgb[i, 0], rgb[i, 1], rgb[i, 2] = _house_rgb(f, bary[i, 0], bary[i, 1], normals, uv, tex, sun,
                                                         ambient, textured)
        elif g == ground_id:
            gj, gi = _ground_cell(rays, t, i, grass_tile, gs)
            shade = _ground_shade(sun, ambient)
            for c in range(3):
                rgb[i, c] = grass[gj, gi, c] * shade
            if want_normals:
                nrm[i, 2] = 1.0
        else:
            for c in range(3):
                rgb[i, c] = sky[c]


@njit(cache=True, nogil=True)
def _ground_colours(grass, sun, ambient, rgb, gray):
    """The final uint8 colour and luma of every grass texel, as a one-sample pixel gets them."""
    shade = _ground_shade(sun, ambient)
    for j in range(grass.shape[0]):
        for i in range(grass.shape[1]):
            for c in range(3):
                rgb[j, i, c] = _to_uint8(np.float64(np.float32(grass[j, i, c] * shade)))
            gray[j, i] = _luma_px(rgb[j, i, 0], rgb[j, i, 1], rgb[j, i, 2])


@njit(cache=True, nogil=True)
def _shade_one_sample(gid, prim, bary, t, rays, house_id, ground_id, normals, uv, tex, ground_rgb,
                      ground_gray, grass_tile, sun, ambient, sky, want_rgb, rgb, gray, depth, mask):
    """One sample per pixel: colour straight to uint8 RGB (if ``want_rgb``) and luma, with depth
    (house and ground) and the house mask, in one pass. Equal, bit for bit, to shading floats
    and then pooling them; the ground's colours come from its per-texel table."""
    textured = tex.shape[0] > 1
    gs = ground_rgb.shape[0]
    sky_u8 = (_to_uint8(np.float64(sky[0])), _to_uint8(np.float64(sky[1])), _to_uint8(np.float64(sky[2])))
    sky_y = _luma_px(sky_u8[0], sky_u8[1], sky_u8[2])
    for i in range(gid.shape[0]):
        g = gid[i]
        mask[i] = g == house_id
        if g == house_id:
            r, gr, b = _house_rgb(prim[i], bary[i, 0], bary[i, 1], normals, uv, tex, sun, ambient, textured)
            r8 = _to_uint8(np.float64(np.float32(r)))
            g8 = _to_uint8(np.float64(np.float32(gr)))
            b8 = _to_uint8(np.float64(np.float32(b)))
            gray[i] = _luma_px(r8, g8, b8)
            if want_rgb:
                rgb[i, 0], rgb[i, 1], rgb[i, 2] = r8, g8, b8
            depth[i] = t[i]
        elif g == ground_id:
            gj, gi = _ground_cell(rays, t, i, grass_tile, gs)
            gray[i] = ground_gray[gj, gi]
            if want_rgb:
                rgb[i, 0], rgb[i, 1], rgb[i, 2] = ground_rgb[gj, gi, 0], ground_rgb[gj, gi, 1], ground_rgb[gj, gi, 2]
            depth[i] = t[i]
        else:
            gray[i] = sky_y
            if want_rgb:
                rgb[i, 0], rgb[i, 1], rgb[i, 2] = sky_u8
            depth[i] = np.inf


_MISS = np.uint32(0xFFFFFFFF)   # Embree's invalid id: what open3d reports for a miss


@njit(cache=True, nogil=True)
def _box_windows(poses, fx, fy, cx, cy, s, H, W, box, out):
    """Per pose, the pixel window [r0, r1) x [c0, c1) of an (H, W) image (``s`` sub-pixels a
    side) that holds the projection of ``box``'s corners, a pixel wider on every side; the
    whole image when a corner is not in front of the camera."""
    for i in range(poses.shape[0]):
        m = poses[i]
        u0, u1, v0, v1 = np.inf, -np.inf, np.inf, -np.inf
        behind = False
        for k in range(8):
            px = box[k & 1, 0] - m[0, 3]
            py = box[(k >> 1) & 1, 1] - m[1, 3]
            pz = box[(k >> 2) & 1, 2] - m[2, 3]
            x = m[0, 0] * px + m[1, 0] * py + m[2, 0] * pz
            y = m[0, 1] * px + m[1, 1] * py + m[2, 1] * pz
            z = m[0, 2] * px + m[1, 2] * py + m[2, 2] * pz
            if z <= 1e-6:
                behind = True
                break
            u = s * (fx * x / z + cx) - 0.5
            v = s * (fy * y / z + cy) - 0.5
            u0, u1, v0, v1 = min(u0, u), max(u1, u), min(v0, v), max(v1, v)
        if behind:
            out[i, 0], out[i, 1], out[i, 2], out[i, 3] = 0, H, 0, W
        else:
            out[i, 0] = min(H, max(0, int(math.floor(v0)) - 1))
            out[i, 1] = min(H, max(0, int(math.ceil(v1)) + 2))
            out[i, 2] = min(W, max(0, int(math.floor(u0)) - 1))
            out[i, 3] = min(W, max(0, int(math.ceil(u1)) + 2))


@njit(cache=True, nogil=True)
def _box_hits(rays, box, windows, offset, keep):
    """Flat indices (plus ``offset``) of the (N, H, W, 6) rays (origin, direction; t >= 0)
    within each image's window (``windows`` (N, 4): r0, r1, c0, c1) that meet the
    axis-aligned ``box`` ((2, 3): min and max corners), into ``keep``; returns how many."""
    H, W = rays.shape[1], rays.shape[2]
    m = 0
    for i in range(rays.shape[0]):
        for r in range(windows[i, 0], windows[i, 1]):
            for c in range(windows[i, 2], windows[i, 3]):
                t0, t1 = 0.0, np.inf
                for a in range(3):
                    o = np.float64(rays[i, r, c, a])
                    d = np.float64(rays[i, r, c, 3 + a])
                    if d == 0.0:
                        if o < box[0, a] or o > box[1, a]:
                            t1 = -1.0
                        continue
                    ta = (box[0, a] - o) / d
                    tb = (box[1, a] - o) / d
                    if ta > tb:
                        ta, tb = tb, ta
                    t0 = max(t0, ta)
                    t1 = min(t1, tb)
                if t0 <= t1:
                    keep[m] = offset + (i * H + r) * W + c
                    m += 1
    return m


@njit(cache=True, nogil=True)
def _scatter_hits(keep, t, gid, prim, uv, t_out, gid_out, prim_out, uv_out):
    for j in range(keep.shape[0]):
        i = keep[j]
        t_out[i] = t[j]
        gid_out[i] = gid[j]
        prim_out[i] = prim[j]
        uv_out[i, 0] = uv[j, 0]
        uv_out[i, 1] = uv[j, 1]


@njit(cache=True, nogil=True)
def _ground_hits(rays, t, gid, half_width, ground_id):
    """Rays that miss the house and go down hit the ground square (z = 0, |x|, |y| <=
    ``half_width``): set their t and geometry id in place."""
    for i in range(rays.shape[0]):
        if gid[i] != 0xFFFFFFFF:
            continue
        dz = rays[i, 5]
        if dz >= 0.0:
            continue
        tg = -rays[i, 2] / dz
        if tg <= 0.0:
            continue
        x = rays[i, 0] + tg * rays[i, 3]
        y = rays[i, 1] + tg * rays[i, 4]
        if abs(x) <= half_width and abs(y) <= half_width:
            t[i] = tg
            gid[i] = ground_id


@njit(cache=True, nogil=True)
def _rays_kernel(poses, fx, fy, cx, cy, s, out):
    """Fill ``out`` (N, H, W, 6) with each pose's origin and its pixel directions (camera z = 1)
    rotated to the world; ``s`` sub-pixels per pixel side."""
    H, W = out.shape[1], out.shape[2]
    for i in range(poses.shape[0]):
        m = poses[i]
        for r in range(H):
            dy = ((r + 0.5) / s - cy) / fy
            for c in range(W):
                dx = ((c + 0.5) / s - cx) / fx
                o = out[i, r, c]
                o[0], o[1], o[2] = m[0, 3], m[1, 3], m[2, 3]
                o[3] = m[0, 0] * dx + m[0, 1] * dy + m[0, 2]
                o[4] = m[1, 0] * dx + m[1, 1] * dy + m[1, 2]
                o[5] = m[2, 0] * dx + m[2, 1] * dy + m[2, 2]


@njit(cache=True, nogil=True)
def _luma(rgb, out):
    """ITU-R 601 luma of uint8 RGB (N, H, W, 3), rounded, into uint8 ``out`` (N, H, W)."""
    for i in range(out.shape[0]):
        for r in range(out.shape[1]):
            for c in range(out.shape[2]):
                out[i, r, c] = _luma_px(rgb[i, r, c, 0], rgb[i, r, c, 1], rgb[i, r, c, 2])


@njit(cache=True, nogil=True)
def _pool_to_uint8(rgb, s, out):
    """Average ``s`` x ``s`` blocks of float RGB in [0, 1] into uint8 ``out`` (N, H/s, W/s, 3)."""
    inv = 1.0 / (s * s)
    for i in range(out.shape[0]):
        for r in range(out.shape[1]):
            for c in range(out.shape[2]):
                for k in range(3):
                    acc = 0.0
                    for a in range(s):
                        for b in range(s):
                            acc += rgb[i, r * s + a, c * s + b, k]
                    out[i, r, c, k] = _to_uint8(acc * inv)


def _pool(img: np.ndarray, s: int) -> np.ndarray:
    n, h, w = img.shape[:3]
    return img.reshape(n, h // s, s, w // s, s, -1).mean(axis=(2, 4))


def framing_distance(radius: float, camera: Camera = Camera(), margin: float = 1.15) -> float:
    """Distance at which a sphere of ``radius`` fills the camera's narrower field of view."""
    half = math.atan(min(camera.width / (2 * camera.fx), camera.height / (2 * camera.fy)))
    return margin * radius / math.sin(half)
