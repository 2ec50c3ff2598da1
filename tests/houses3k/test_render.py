import numpy as np
import pytest

from houses3k.render.camera import Camera, look_at, orbit_pose, orbit_position
from houses3k.render.scene import Scene


def _box_scene():
    import trimesh

    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    return Scene(box.vertices, box.faces)


def test_depth_is_planar_z_depth():
    scene = _box_scene()
    cam = Camera().resized(64, 48)
    pose = look_at((0.0, 5.0, 0.0), (0.0, 0.0, 0.0))
    out = scene.render(pose, cam, outputs=("depth", "mask", "rgb"))
    depth, mask = out["depth"][0], out["mask"][0]
    assert mask[24, 32] and not mask[0, 0]
    # the face at y = 1 is 4 units in front of the camera at every pixel, not just the centre
    assert np.allclose(depth[mask], 4.0, atol=1e-4)
    assert np.isinf(depth[~mask]).all()
    assert out["rgb"].shape == (1, 48, 64, 3) and out["rgb"].dtype == np.uint8


def test_orbit_matches_the_reference_convention():
    p = orbit_position(90.0, 0.0, 100.0)
    assert np.allclose(p, [100.0, 0.0, 0.0], atol=1e-9)      # az 90: +x
    p = orbit_position(0.0, 45.0, 150.0)
    assert np.allclose(p, [0.0, 150 * np.cos(np.pi / 4), 150 * np.sin(np.pi / 4)])
    pose = orbit_pose(30.0, 20.0, 10.0)
    assert np.allclose(pose[:3, 2], -pose[:3, 3] / np.linalg.norm(pose[:3, 3]))   # looks at origin


def test_batched_render_equals_single_renders():
    scene = _box_scene()
    cam = Camera().resized(32, 24)
    poses = np.stack([orbit_pose(a, 30.0, 6.0) for a in (0, 90, 200)])
    batch = scene.render(poses, cam)
    for i, p in enumerate(poses):
        one = scene.render(p, cam)
        assert np.array_equal(batch["rgb"][i], one["rgb"][0])
        assert np.array_equal(batch["depth"][i], one["depth"][0])



def test_the_ground_is_hit_where_a_ray_meets_z0_and_the_house_stands_in_front_of_it():
    import trimesh

    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    box.apply_translation((0.0, 0.0, 1.0))                 # standing on the ground
    scene = Scene(box.vertices, box.faces, ground_size=10.0)
    cam = Camera().resized(64, 48)
    pose = look_at((0.0, -8.0, 3.0), (0.0, 0.0, 0.0))
    out = scene.render(pose, cam, outputs=("depth", "material", "mask"))
    depth, mat = out["depth"][0], out["material"][0]
    rays = scene.rays(pose, cam)[0]
    on_ground = mat == -2
    assert on_ground.any() and out["mask"][0].any() and (mat == -1).any()   # ground, house and sky
    # planar depth of the ground pixels: where each ray crosses z = 0
    t = -rays[..., 2] / rays[..., 5]
    assert np.allclose(depth[on_ground], t[on_ground], rtol=1e-5)
    x, y = (rays[..., 0] + t * rays[..., 3]), (rays[..., 1] + t * rays[..., 4])
    assert (np.abs(x[on_ground]) <= 10).all() and (np.abs(y[on_ground]) <= 10).all()
    # the house's pixels are nearer than the ground behind them
    house = out["mask"][0] & (rays[..., 5] < 0)
    assert (depth[house] <= t[house] + 1e-4).all()


def test_culling_rays_by_the_house_box_changes_no_hit():
    """Only rays that meet the house's bounding box reach Embree; every output must be what
    casting all of them gives, bit for bit, also with the camera inside the box and with
    supersampling."""
    import open3d as o3d

    from houses3k import build_house

    house = build_house("BAT6_SETA_HOUSE44", seed=0)
    scene = Scene.from_house(house, scale=75.0 / np.linalg.norm(house.geometry.vertices, axis=1).max())
    lo, hi = scene.vertices.min(axis=0), scene.vertices.max(axis=0)
    inside = (lo + hi) / 2 + np.array([0.3, 0.2, 0.1]) * (hi - lo)
    poses = [orbit_pose(a, e, d) for a, e, d in ((0, 45, 150), (135, 10, 100), (260, 80, 125))]
    poses.append(look_at(inside, lo))
    for cam, ss in ((Camera().resized(80, 60), 1), (Camera().resized(48, 36), 2)):
        for pose in poses:
            rays = scene.rays(pose, cam, ss)
            flat = rays.reshape(-1, 6)
            full = scene._embree().cast_rays(o3d.core.Tensor(np.ascontiguousarray(flat)), nthreads=1)
            keep = scene._candidates(pose[None], rays, cam, ss, 0)
            assert 0 < len(keep) < len(flat) or np.allclose(pose[:3, 3], inside)
            for got in (scene.cast(flat, nthreads=1), scene._cast_kept(flat, keep, 1)):
                for k in ("t_hit", "geometry_ids", "primitive_ids", "primitive_uvs"):
                    assert np.array_equal(got[k], full[k].numpy()), k


def test_one_sample_shading_equals_shading_floats_then_pooling():
    """The env's one-pass path (colour straight to uint8, the ground from its texel table) must
    give what the general path (float colour, pooled) gives, which normals force."""
    from houses3k import build_house

    house = build_house("BAT9_SETB_HOUSE12", seed=0)
    scene = Scene.from_house(house, scale=75.0 / np.linalg.norm(house.geometry.vertices, axis=1).max(),
                             ground=True)
    cam = Camera().resized(96, 72)
    poses = np.stack([orbit_pose(a, e, d) for a, e, d in ((0, 45, 150), (135, 10, 100), (260, 80, 125))])
    fast = scene.render(poses, cam, outputs=("rgb", "gray", "depth", "mask", "material"))
    slow = scene.render(poses, cam, outputs=("rgb", "gray", "depth", "mask", "material", "normals"))
    assert (fast["material"] == -2).any() and (fast["material"] == -1).any() and fast["mask"].any()
    for k in fast:
        assert np.array_equal(fast[k], slow[k]), k
    gray_only = scene.render(poses, cam, outputs=("gray", "depth"))
    assert set(gray_only) == {"gray", "depth"} and np.array_equal(gray_only["gray"], slow["gray"])


def test_rasterised_views_find_the_hits_the_ray_caster_finds():
    from houses3k import build_house
    from houses3k.render.raster import closed_outward

    house = build_house("BAT12_SETA_HOUSE1", seed=0)
    scene = Scene.from_house(house, scale=75.0 / np.linalg.norm(house.geometry.vertices, axis=1).max(),
                             ground=True)
    assert scene._closed                                   # so back faces are culled
    cam = Camera().resized(160, 120)
    rng = np.random.default_rng(0)
    poses = np.stack([orbit_pose(rng.uniform(0, 360), rng.uniform(10, 80), rng.uniform(100, 150))
                      for _ in range(6)])
    outs = ("gray", "depth", "mask", "material")
    ray = scene.render(poses, cam, outputs=outs, nthreads=1)
    ras = scene.render(poses, cam, outputs=outs, nthreads=1, engine="raster")
    assert ray["mask"].mean() > 0.05
    assert (ray["material"] == ras["material"]).mean() > 0.999          # house, ground and sky
    both = ray["mask"] & ras["mask"]
    assert np.allclose(ras["depth"][both], ray["depth"][both], rtol=1e-4)
    ground = (ray["material"] == -2) & (ras["material"] == -2)
    assert np.array_equal(ras["depth"][ground], ray["depth"][ground])  # the same analytic ground
    assert (np.abs(ras["gray"].astype(int) - ray["gray"]) > 2).mean() < 1e-3
    # a mesh with a hole is not closed, nor one turned inside out: their back faces must stay
    v, f = house.geometry.vertices, np.asarray(house.geometry.faces)
    assert closed_outward(v, f) and not closed_outward(v, f[1:]) and not closed_outward(v, f[:, ::-1])


def test_raster_falls_back_to_rays_when_a_vertex_is_behind_the_camera():
    scene = _box_scene()
    cam = Camera().resized(32, 24)
    inside = look_at((0.2, 0.1, 0.3), (1.0, 0.0, 0.0))
    for pose in (inside, orbit_pose(30.0, 20.0, 6.0)):
        ray = scene.render(pose, cam, outputs=("depth", "mask"))
        ras = scene.render(pose, cam, outputs=("depth", "mask"), engine="raster")
        assert ray["mask"].all() if pose is inside else ray["mask"].any()
        assert np.array_equal(ray["mask"], ras["mask"])
        assert np.allclose(ray["depth"][ray["mask"]], ras["depth"][ras["mask"]], rtol=1e-5)
    with pytest.raises(ValueError, match="engine"):
        scene.render(inside, cam, engine="opengl")
