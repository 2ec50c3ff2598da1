"""The occupancy grid behind the information-gain baseline: what a depth image clears and fills,
and which views it scores as new."""
import numpy as np

from houses3k.render.camera import Camera
from scanrl.poses import Pose
from scanrl.recon.occupancy import L_MAX, OccupancyGrid


def _wall_depth(camera, distance):
    """A plane facing the camera at ``distance`` (planar depth): every pixel the same."""
    return np.full((camera.height, camera.width), distance, dtype=np.float32)


def test_the_ground_starts_known_and_the_air_unknown():
    g = OccupancyGrid(lo=-20.0, hi=20.0, voxel=2.0)
    assert g.n == 20
    cells = g.logodds.reshape(g.n, g.n, g.n)
    assert (cells[:, :, :10] == L_MAX).all() and (cells[:, :, 10:] == 0).all()
    assert g.seen.reshape(g.n, g.n, g.n)[:, :, 10:].sum() == 0


def test_a_view_marks_its_rays_free_and_their_ends_occupied_and_then_gains_less():
    cam = Camera().resized(32, 24)
    pose = Pose(0.0, 30.0, 60.0).camera_to_world()
    g = OccupancyGrid(lo=-80.0, hi=80.0, voxel=4.0, max_depth=100.0)
    before = g.unobserved_gain(pose, cam, rays=(32, 24), bound=75.0)
    assert before > 0
    g.update(_wall_depth(cam, 40.0), pose, cam.fx, cam.fy, cam.cx, cam.cy, stride=1)
    air = g.logodds.reshape(g.n, g.n, g.n)[:, :, g.n // 2:]
    assert (air < 0).any() and (air > 0).any()   # free cells along the rays, and the wall where they end
    after = g.unobserved_gain(pose, cam, rays=(32, 24), bound=75.0)
    assert after < before
    # the opposite side of the grid is still unseen: a view from there gains more than the one taken
    other = Pose(180.0, 30.0, 60.0).camera_to_world()
    assert g.unobserved_gain(other, cam, rays=(32, 24), bound=75.0) > after
