import numpy as np

from houses3k.render import Camera, Scene, look_at, orbit_pose, orbit_position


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


def test_the_embreex_backend_renders_what_open3d_renders():
    import pytest

    from houses3k.house import build_house

    house = build_house("BAT1_SETA_HOUSE3")
    a = Scene.from_house(house, ground=True)
    b = Scene.from_house(house, ground=True, backend="embreex")
    poses = np.stack([orbit_pose(az, 25.0, 22.0, (0.0, 0.0, 2.0)) for az in (0.0, 130.0)])
    cam = Camera().resized(160, 120)
    ra = a.render(poses, cam, outputs=("rgb", "depth", "mask", "material"))
    rb = b.render(poses, cam, outputs=("rgb", "depth", "mask", "material"))
    assert np.array_equal(ra["mask"], rb["mask"]) and np.array_equal(ra["material"], rb["material"])
    assert np.array_equal(np.isinf(ra["depth"]), np.isinf(rb["depth"]))
    fin = np.isfinite(ra["depth"])
    assert np.abs(ra["depth"][fin] - rb["depth"][fin]).max() < 1e-3          # metres; last-bit differences
    # a last-bit t can move a hit across a texel edge of the nearest-sampled grass
    off = np.abs(ra["rgb"].astype(int) - rb["rgb"].astype(int)).max(axis=-1) > 2
    assert off.mean() < 0.002
    with pytest.raises(ValueError, match="unknown ray backend 'optix'"):
        Scene.from_house(house, backend="optix")
