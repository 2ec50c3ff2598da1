"""A CPU renderer on Embree ray casting (``open3d.t.geometry.RaycastingScene``), or on a
z-buffer rasteriser (:mod:`houses3k.render.raster`) that finds the same hits faster for small views.

One ray per pixel centre (optional supersampling), pinhole intrinsics, poses as camera-to-world
matrices in the OpenCV convention (x right, y down, z forward). Outputs: RGB (uint8), planar
z-depth (float32, in scene units; ``inf`` where a ray hits nothing), and on request normals,
material ids (-1 for background, -2 for the ground) and a house mask. Shading: bilinear texture
lookup at the hit's barycentric UVs, Lambertian sun plus sky ambient, an optional grass ground
at z = 0 and a plain sky. Many poses render in one call.
"""
from __future__ import annotations

import numpy as np
from PIL import Image

from houses3k.render.camera import Camera
from houses3k.render.kernels import (
    _MISS,
    _NO_GRASS,
    _NO_GROUND_LUT,
    _NO_TEXTURE,
    _NO_UV,
    _box_hits,
    _box_windows,
    _ground_colours,
    _ground_hits,
    _luma,
    _pool,
    _pool_to_uint8,
    _rays_kernel,
    _scatter_hits,
    _shade_kernel,
    _shade_one_sample,
)
from houses3k.render.raster import closed_outward, rasterize

SKY_RGB = np.array([0.72, 0.80, 0.90], dtype=np.float32)


def _grass(rng: np.random.Generator, size: int = 512) -> np.ndarray:
    assert size & (size - 1) == 0, "the grass tile wraps by masking: its size is a power of two"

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
        # skip Embree, where even a miss pays for a traversal of the BVH. The box is grown by
        # a hair so that no ray that Embree would hit is culled by rounding.
        lo, hi = self.vertices.min(axis=0).astype(np.float64), self.vertices.max(axis=0).astype(np.float64)
        pad = 1e-4 * float(np.max(hi - lo)) + 1e-6
        self._box = np.stack([lo - pad, hi + pad])

        self._closed = closed_outward(self.vertices, self.faces)   # back faces can be culled
        # the Embree scene is built on the first ray cast (:meth:`_embree`): the rasteriser's views
        # never need it, so an env that only rasterises never loads open3d. The house is the
        # scene's first geometry, which open3d numbers 0.
        self._scene = None
        self._house_id = 0
        self.ground_size = float(ground_size)
        self._ground_id = None
        self._ground_lut: tuple[np.ndarray, np.ndarray] | None = None   # grass texel -> (RGB, luma), made on first use
        if ground_size > 0:
            # the ground is intersected analytically, not by Embree: two triangles spanning the
            # whole scene sit in every ray's path through the BVH, which makes every ray dearer. The
            # house stands on z = 0, so a downward ray that hits it does so before the ground.
            self._ground_id = self._house_id + 1
            self._grass = _grass(np.random.Generator(np.random.PCG64(seed)))

    @classmethod
    def from_house(cls, house, scale: float = 1.0, ground: bool = False, flat_grey: bool = False,
                   **kw) -> "Scene":
        """Scene of a :class:`houses3k.builder.House`, positions multiplied by ``scale``."""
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

    def _embree(self):
        """The house's Embree scene (open3d), built on first use."""
        if self._scene is None:
            # open3d: heavy, loaded only where rays are cast
            import open3d as o3d

            scene = o3d.t.geometry.RaycastingScene()
            gid = scene.add_triangles(o3d.core.Tensor(self.vertices), o3d.core.Tensor(self.faces))
            if gid != self._house_id:
                raise RuntimeError(f"open3d numbered the house {gid}, expected {self._house_id}")
            self._scene = scene
        return self._scene

    def _cast_kept(self, rays: np.ndarray, keep: np.ndarray, nthreads: int) -> dict[str, np.ndarray]:
        """:meth:`cast` of (N, 6) ``rays`` of which only those at indices ``keep`` can hit the
        house; the rest are misses, or the ground."""
        # open3d: heavy, loaded only where rays are cast
        import open3d as o3d

        n = len(rays)
        hit = {"t_hit": np.full(n, np.inf, dtype=np.float32),
               "geometry_ids": np.full(n, _MISS, dtype=np.uint32),
               "primitive_ids": np.full(n, _MISS, dtype=np.uint32),
               "primitive_uvs": np.zeros((n, 2), dtype=np.float32)}
        if len(keep):
            sub = rays if len(keep) == n else rays[keep]
            res = self._embree().cast_rays(o3d.core.Tensor(sub), nthreads=nthreads)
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
        "embree" casts rays, "raster" rasterises the triangles (:mod:`houses3k.render.raster`; the same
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
        hits = [self._raster_hits(poses, rays, cam, ss) for (cam, _, ss), rays in zip(specs, all_rays, strict=False)] \
            if engine == "raster" else [None]
        if any(h is None for h in hits):
            keep, off = [], 0
            for (cam, _, ss), rays in zip(specs, all_rays, strict=False):
                keep.append(self._candidates(poses, rays, cam, ss, off))
                off += rays.shape[0] * rays.shape[1] * rays.shape[2]
            flat = (all_rays[0].reshape(-1, 6) if len(specs) == 1
                    else np.concatenate([r.reshape(-1, 6) for r in all_rays]))
            hit = self._cast_kept(flat, np.concatenate(keep) if len(keep) > 1 else keep[0], nthreads)
            hits, off = [], 0
            for rays in all_rays:
                n = rays.shape[0] * rays.shape[1] * rays.shape[2]
                hits.append({k: v[off : off + n] for k, v in hit.items()})
                off += n
        out = []
        for (_cam, outputs, ss), rays, hit in zip(specs, all_rays, hits, strict=False):
            part = {k: v.reshape(rays.shape[:3] + v.shape[1:]) for k, v in hit.items()}
            out.append(self._shade(rays, part, outputs, ss))
        return out

    def _raster_hits(
        self, poses: np.ndarray, rays: np.ndarray, camera: Camera, supersample: int
    ) -> dict[str, np.ndarray] | None:
        """:meth:`cast`'s hits of the (N, H, W, 6) ``rays`` of ``poses``, found by
        rasterising; None when a pose cannot be rasterised."""
        n, h, w = rays.shape[:3]
        t = np.empty((n, h, w), dtype=np.float32)
        prim = np.empty((n, h, w), dtype=np.uint32)
        bary = np.empty((n, h, w, 2), dtype=np.float32)
        for i in range(n):
            if not rasterize(
                self.vertices,
                self.faces,
                poses[i],
                camera.fx,
                camera.fy,
                camera.cx,
                camera.cy,
                supersample,
                t[i],
                prim[i],
                bary[i],
                self._closed,
            ):
                return None
        hit = {
            "t_hit": t.reshape(-1),
            "primitive_ids": prim.reshape(-1),
            "primitive_uvs": bary.reshape(-1, 2),
            "geometry_ids": np.where(prim.reshape(-1) == _MISS, _MISS, np.uint32(self._house_id)).astype(np.uint32),
        }
        return self._add_ground(rays.reshape(-1, 6), hit)

    def _add_ground(self, rays: np.ndarray, hit: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Set the ground's hits among the (N, 6) ``rays`` that missed the house, in place."""
        if self._ground_id is not None:
            _ground_hits(
                rays, hit["t_hit"], hit["geometry_ids"], np.float32(self.ground_size), np.uint32(self._ground_id)
            )
        return hit

    def _shade(
        self, rays: np.ndarray, hit: dict[str, np.ndarray], outputs: tuple[str, ...], supersample: int
    ) -> dict[str, np.ndarray]:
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
            _shade_kernel(
                gid.reshape(-1),
                prim.reshape(-1),
                bary.reshape(-1, 2),
                t.reshape(-1),
                rays.reshape(-1, 6),
                np.int64(self._house_id),
                np.int64(-1 if self._ground_id is None else self._ground_id),
                self.normals,
                uv,
                tex,
                grass,
                self.sun,
                np.float32(self.ambient),
                np.float32(self.ground_size / 40 if self.ground_size else 1.0),
                SKY_RGB,
                rgb.reshape(-1, 3),
                nrm.reshape(-1, 3),
                want_normals,
            )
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

    def _shade_one_sample(
        self, rays: np.ndarray, hit: dict[str, np.ndarray], outputs: tuple[str, ...]
    ) -> dict[str, np.ndarray]:
        """:meth:`_shade` without supersampling: colour, luma, depth and mask in one pass,
        straight to their output types (the env's hot path)."""
        gid, t = hit["geometry_ids"], hit["t_hit"]
        shape = t.shape
        if self._ground_id is not None and self._ground_lut is None:
            self._ground_lut = (
                np.empty(self._grass.shape, dtype=np.uint8),
                np.empty(self._grass.shape[:2], dtype=np.uint8),
            )
            _ground_colours(self._grass, self.sun, np.float32(self.ambient), *self._ground_lut)
        ground_rgb, ground_gray = self._ground_lut or _NO_GROUND_LUT
        want_rgb = "rgb" in outputs
        rgb = np.empty(shape + (3,) if want_rgb else (1, 3), dtype=np.uint8)
        gray = np.empty(shape, dtype=np.uint8)
        depth = np.empty(shape, dtype=np.float32)
        mask = np.empty(shape, dtype=np.bool_)
        _shade_one_sample(
            gid.reshape(-1),
            hit["primitive_ids"].reshape(-1),
            hit["primitive_uvs"].reshape(-1, 2),
            t.reshape(-1),
            rays.reshape(-1, 6),
            np.int64(self._house_id),
            np.int64(-1 if self._ground_id is None else self._ground_id),
            self.normals,
            self.uv if self.uv is not None else _NO_UV,
            self.texture if self.texture is not None and self.uv is not None else _NO_TEXTURE,
            ground_rgb,
            ground_gray,
            np.float32(self.ground_size / 40 if self.ground_size else 1.0),
            self.sun,
            np.float32(self.ambient),
            SKY_RGB,
            want_rgb,
            rgb.reshape(-1, 3),
            gray.reshape(-1),
            depth.reshape(-1),
            mask.reshape(-1),
        )
        out = {"gray": gray, "depth": depth, "mask": mask}
        if want_rgb:
            out["rgb"] = rgb
        if "material" in outputs:
            mat = np.full(shape, -1, dtype=np.int32)
            mat[mask] = self.face_material[hit["primitive_ids"][mask].astype(np.int64)]
            mat[np.isfinite(depth) & ~mask] = -2
            out["material"] = mat
        return {k: out[k] for k in outputs if k in out}
