"""Camera poses and the actions that move them, against the conventions the env's card states."""
import numpy as np
import pytest

from scanrl.poses import DISCRETE_ACTIONS, Pose, continuous_step, discrete_step

LEVELS_EL, LEVELS_D = (20.0, 45.0, 70.0), (100.0, 125.0, 150.0)


def step(pose, action):
    return discrete_step(pose, action, 45.0, LEVELS_EL, LEVELS_D)


def test_position_follows_the_stated_convention_and_the_camera_looks_at_the_origin():
    p = Pose(90.0, 30.0, 100.0)
    el = np.radians(30.0)
    assert np.allclose(p.position(), [100 * np.cos(el), 0.0, 100 * np.sin(el)], atol=1e-9)
    m = p.camera_to_world()
    assert m.shape == (4, 4) and np.allclose(m[:3, 3], p.position())
    assert np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-9)
    # the origin is in front of the camera, on its optical axis (+z or -z, the matrix's convention)
    to_origin = -p.position() / np.linalg.norm(p.position())
    assert np.isclose(abs(np.dot(m[:3, 2], to_origin)), 1.0)


def test_a_pose_aimed_higher_keeps_its_position_and_looks_at_its_aim():
    low, high = Pose(30.0, 20.0, 100.0), Pose(30.0, 20.0, 100.0, aim_height=15.0)
    assert np.array_equal(low.position(), high.position()) and low != high
    assert np.array_equal(low.camera_to_world(), Pose(30.0, 20.0, 100.0, 0.0).camera_to_world())
    m = high.camera_to_world()
    to_aim = np.array([0.0, 0.0, 15.0]) - high.position()
    assert np.isclose(abs(np.dot(m[:3, 2], to_aim / np.linalg.norm(to_aim))), 1.0)


def test_cached_matrices_are_copies_and_ignored_by_equality():
    a = Pose(10.0, 20.0, 100.0)
    m = a.camera_to_world()
    m[:] = 0
    assert not np.allclose(a.camera_to_world(), 0)
    assert a == Pose(10.0, 20.0, 100.0) and hash(a) == hash(Pose(10.0, 20.0, 100.0))


def test_discrete_actions_wrap_azimuth_and_clamp_levels():
    p = Pose(0.0, 45.0, 150.0)
    assert step(p, 1).azimuth_deg == 315.0 and step(Pose(315.0, 45.0, 150.0), 0).azimuth_deg == 0.0
    assert step(p, 2).elevation_deg == 70.0 and step(step(p, 2), 2).elevation_deg == 70.0
    assert step(p, 3).elevation_deg == 20.0
    assert step(p, 4).distance == 150.0 and step(p, 5).distance == 125.0
    assert step(Pose(0.0, 45.0, 100.0), 5).distance == 100.0
    for a in range(len(DISCRETE_ACTIONS)):   # one axis moves, the others stay
        q = step(p, np.int64(a))
        assert sum(x != y for x, y in zip(p.as_array(), q.as_array(), strict=True)) <= 1


@pytest.mark.parametrize("bad", [6, -1, 2.0, True, "0"])
def test_a_bad_discrete_action_names_the_actions(bad):
    with pytest.raises(ValueError, match=r"integer 0..5 \(\+azimuth"):
        step(Pose(0.0, 45.0, 150.0), bad)


def test_continuous_actions_move_and_clamp():
    p = Pose(350.0, 75.0, 140.0)
    q = continuous_step(p, np.array([20.0, 10.0, 25.0]), (45.0, 35.0, 25.0), (10.0, 80.0), (100.0, 150.0))
    assert (q.azimuth_deg, q.elevation_deg, q.distance) == pytest.approx((10.0, 80.0, 150.0))
    with pytest.raises(ValueError, match="out of range"):
        continuous_step(p, [46.0, 0.0, 0.0], (45.0, 35.0, 25.0), (10.0, 80.0), (100.0, 150.0))
    with pytest.raises(ValueError, match="NaN or infinite"):
        continuous_step(p, [np.nan, 0.0, 0.0], (45.0, 35.0, 25.0), (10.0, 80.0), (100.0, 150.0))
    with pytest.raises(ValueError, match="3 components"):
        continuous_step(p, [1.0, 0.0], (45.0, 35.0, 25.0), (10.0, 80.0), (100.0, 150.0))
