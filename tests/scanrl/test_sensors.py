"""The env's sensors: a depth frame needs no texture, the seen map is the fusion state turned to the
camera, the vector env gives the single env's observations with any sensor, and a bad sensor is
refused in one line."""
import numpy as np
import pytest

from scanrl.config import EnvConfig
from scanrl.env import ScanEnv
from scanrl.sensors import CAMERA, SEEN, SENSORS, UNSEEN, SeenMap, depth_frame

ACTIONS = (0, 2, 0, 5, 1, 3)


def _episode(house, sensor):
    env = ScanEnv(house=house, sensor=sensor, target_store=None)
    obs = [env.reset(seed=0)[0]]
    for a in ACTIONS:
        obs.append(env.step(a)[0])
    return env, np.stack(obs)


def test_a_depth_frame_is_the_same_for_two_paints_of_one_geometry_where_gray_differs():
    _, depth_a = _episode("BAT1_SETA_HOUSE3", "depth")
    _, depth_b = _episode("BAT1_SETB_HOUSE3", "depth")
    _, gray_a = _episode("BAT1_SETA_HOUSE3", "gray")
    _, gray_b = _episode("BAT1_SETB_HOUSE3", "gray")
    assert np.array_equal(depth_a, depth_b) and not np.array_equal(gray_a, gray_b)
    assert depth_a.shape == gray_a.shape and depth_a[-1, 0].std() > 10   # a picture, not a flat field


def test_depth_frames_are_bright_near_dark_far_and_black_where_nothing_is_hit():
    d = np.full((120, 160), np.inf, dtype=np.float32)
    d[:, :80] = 30.0
    d[:, 80:120] = 200.0
    img = depth_frame(d, 84, 25.0, 225.0)
    assert img[:, :30].min() > 240 and 0 < img[:, 45:55].mean() < 40 and img[:, 70:].max() == 0


def test_the_seen_map_is_the_fusion_state_and_turns_with_the_camera():
    env, obs = _episode("BAT1_SETA_HOUSE3", "depth+seen")
    maps = obs[:, -1]
    # as coverage grows the unseen part shrinks; the earlier channels are frames, not maps
    unseen = [(m == UNSEEN).sum() for m in maps]
    assert unseen[-1] < unseen[0] and all(b <= a for a, b in zip(unseen[:-1], unseen[1:], strict=True))
    assert np.array_equal(obs[-1, 1], obs[-2, 0])   # the frames shift; the map stays last
    seen = SeenMap(env.target.gt_points, env.target.middle_height, 84)
    covered = env.grid.covered_points()
    a = seen.draw(covered, 0.0, 45.0)
    b = seen.draw(covered, 120.0, 45.0)
    a[a == CAMERA], b[b == CAMERA] = 0, 0
    # a third of a turn: a third of the map's 21 cells (4 pixels each) to the left (a point on a
    # cell's edge may round to the next)
    assert (np.roll(a, -28, axis=1) == b).mean() > 0.99 and (np.roll(a, -24, axis=1) == b).mean() < 0.99
    assert set(np.unique(a)) <= set(range(SEEN, UNSEEN + 1)) | {0}


def test_the_vector_env_gives_the_single_envs_observations_with_a_seen_map():
    from scanrl.vector.inprocess import ScanVecEnv

    kw = {"houses": ["BAT1_SETA_HOUSE3", "BAT1_SETB_HOUSE5"], "sensor": "gray+seen", "target_store": None}
    venv = ScanVecEnv(2, threads=1, **kw)
    got, _ = venv.reset(seed=3)
    singles = [ScanEnv(**kw) for _ in range(2)]
    want = [e.reset(seed=3 + i)[0] for i, e in enumerate(singles)]
    assert np.array_equal(got, np.stack(want))
    for a in (0, 2, 1):
        got, *_ = venv.step(np.array([a, a]))
        want = [e.step(a)[0] for e in singles]
        assert np.array_equal(got, np.stack(want))
    venv.close()


def test_a_sensor_is_named_and_checked():
    assert EnvConfig().sensor == "gray" and "depth+seen" in SENSORS
    with pytest.raises(ValueError, match="sensor must be one of gray, depth"):
        EnvConfig(sensor="rgbd").validate()
    with pytest.raises(ValueError, match="needs frame_stack >= 2"):
        EnvConfig(sensor="gray+seen", frame_stack=1).validate()
    assert EnvConfig.from_dict({"sensor": "depth"}, "card").sensor == "depth"
