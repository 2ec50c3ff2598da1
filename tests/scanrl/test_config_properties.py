"""Properties that hold for every input (hypothesis): an env config survives the trip through a
dict and a policy card, a training config through its TOML, a config or a --set with a bad key or
value is refused naming it, and the plan frame maps a mesh's points to the scene and back for every
unit and up axis."""
import dataclasses
import json

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from groundwork.options import ConfigError
from scanrl.config import EnvConfig
from scanrl.plan import UNITS_M, UP_TO_Z, PlanFrame, frame_pose
from scanrl.recon.tsdf import TSDFConfig

finite = {"allow_nan": False, "allow_infinity": False}
fractions = st.floats(0.01, 1.0, **finite)


def _increasing(lo: float, hi: float, n: int):
    return st.lists(st.floats(lo, hi, **finite), min_size=1, max_size=n, unique=True).map(lambda v: tuple(sorted(v)))


@st.composite
def env_configs(draw) -> EnvConfig:
    radius = draw(st.floats(10.0, 100.0, **finite))
    tsdf = TSDFConfig(voxel=draw(st.floats(0.25, 4.0, **finite)),
                      truncation_voxels=draw(st.floats(1.0, 8.0, **finite)),
                      max_depth=draw(st.floats(50.0, 300.0, **finite)),
                      surface_band=draw(st.floats(0.05, 0.5, **finite)))
    return EnvConfig(
        action_space=draw(st.sampled_from(["discrete", "continuous"])),
        azimuth_step_deg=draw(st.sampled_from([45.0, 22.5, 30.0])),
        elevation_levels_deg=draw(_increasing(0.0, 89.0, 4)),
        distance_levels=draw(_increasing(radius + 1.0, 4 * radius, 3)),
        start_distance=draw(st.none() | st.floats(radius + 1.0, 4 * radius, **finite)),
        min_distance=radius + 1.0, max_distance=4 * radius, scene_radius=radius,
        image_size=draw(st.sampled_from([64, 84])), frame_stack=draw(st.integers(1, 8)),
        depth_width=draw(st.integers(16, 320)), depth_height=draw(st.integers(16, 240)), tsdf=tsdf,
        coverage_threshold=draw(st.floats(0.5, 5.0, **finite)), terminal_coverage=draw(fractions),
        terminal_coverage_by_batch=tuple(sorted(draw(st.dictionaries(st.integers(1, 12), fractions,
                                                                     max_size=3)).items())),
        k_x=draw(st.floats(0.0, 1.0, **finite)), max_steps=draw(st.integers(1, 500)),
        ground=draw(st.booleans()), renderer=draw(st.sampled_from(["raster", "embree"])),
        seed=draw(st.integers(0, 2**31 - 1)), keep_frames=draw(st.booleans()))


@given(cfg=env_configs())
def test_an_env_config_survives_a_dict_and_json(cfg):
    cfg.validate()
    table = dataclasses.asdict(cfg)
    assert EnvConfig.from_dict(table) == cfg
    assert EnvConfig.from_dict(json.loads(json.dumps(table))) == cfg   # tuples as lists, as a card holds them


@given(cfg=env_configs(), key=st.text(st.characters(categories=["Ll", "Nd"], include_characters="_"), min_size=1,
                                      max_size=12))
def test_an_unknown_key_is_refused_naming_it(cfg, key):
    table = dataclasses.asdict(cfg)
    assume(key not in table)
    with pytest.raises(ConfigError) as info:
        EnvConfig.from_dict({**table, key: 1}, "card.json env")
    assert len(info.value.problems) == 1 and "\n" not in str(info.value)
    assert str(info.value).startswith("card.json env: unknown key(s)") and key in str(info.value)


@given(cfg=env_configs(), field=st.sampled_from(["image_size", "frame_stack", "max_steps", "renderer", "ground"]))
def test_a_value_of_the_wrong_type_is_refused_naming_its_key(cfg, field):
    table = dataclasses.asdict(cfg)
    table[field] = [1, 2] if field != "renderer" else 3
    with pytest.raises(ConfigError) as info:
        EnvConfig.from_dict(table, "where")
    assert "\n" not in str(info.value) and field in str(info.value)


@given(cfg=env_configs(), payload=st.binary(min_size=1, max_size=64))
def test_a_policy_card_round_trips(tmp_path_factory, cfg, payload):
    from scanrl.agents.policy_card import make_card, read_card, write_card

    onnx = tmp_path_factory.mktemp("card") / "p.onnx"
    onnx.write_bytes(payload)   # the card names the file's digest: any bytes do
    card = make_card(onnx, env=cfg, algorithm="ppo", network="nature_cnn", config={"seed": cfg.seed})
    write_card(onnx, card)
    back = read_card(onnx)
    assert back == json.loads(json.dumps(card))
    assert EnvConfig.from_card(onnx) == cfg
    assert back["sha256"] == __import__("hashlib").sha256(payload).hexdigest()


vectors = st.lists(st.floats(-1e3, 1e3, **finite), min_size=3, max_size=3).map(np.array)


@given(units=st.sampled_from(sorted(UNITS_M)), up=st.sampled_from(sorted(UP_TO_Z)), shift=vectors,
       scale=st.floats(1e-2, 1e3, **finite), points=st.lists(vectors, min_size=1, max_size=20).map(np.array))
def test_the_plan_frame_maps_mesh_points_to_the_scene_and_back(units, up, shift, scale, points):
    frame = PlanFrame(units, up, UP_TO_Z[up], shift, scale)
    scene = scale * frame.to_metres_z_up(points)
    back = frame.scene_to_mesh(scene)
    assert np.allclose(back, points, rtol=1e-9, atol=1e-9 * (1 + np.abs(points).max()))
    # lengths scale by metres per unit and scene units per metre, whatever the axes
    if len(points) > 1:
        d_mesh = np.linalg.norm(points[1:] - points[:1], axis=1)
        d_scene = np.linalg.norm(scene[1:] - scene[:1], axis=1)
        assert np.allclose(d_scene, d_mesh * UNITS_M[units] * scale, rtol=1e-9, atol=1e-9)
    # a camera pose keeps its centre and stays a rotation
    c2w = np.eye(4)
    c2w[:3, 3] = scene[0]
    out = frame_pose(frame, c2w)
    assert np.allclose(out[:3, 3], back[0], rtol=1e-9, atol=1e-9 * (1 + np.abs(points).max()))
    assert np.allclose(out[:3, :3] @ out[:3, :3].T, np.eye(3)) and np.isclose(np.linalg.det(out[:3, :3]), 1.0)
    # z-up in the scene is the mesh's own up axis
    assert np.allclose(frame.rotation_to_mesh(np.eye(3))[:, 2], np.eye(3)["xyz".index(up)])


@given(env=env_configs(), seed=st.integers(0, 2**31 - 1), episodes=st.integers(1, 10**6),
       gamma=st.floats(0.5, 0.999, **finite), data=st.data())
def test_a_training_config_survives_its_toml(tmp_path_factory, env, seed, episodes, gamma, data):
    from scanrl.agents.runconfig import bundled_configs, config_to_toml, load_config

    base = load_config(data.draw(st.sampled_from(bundled_configs())))
    cfg = dataclasses.replace(base, seed=seed, episodes=episodes, gamma=gamma,
                              env=dataclasses.replace(env, action_space=base.env.action_space))
    path = tmp_path_factory.mktemp("toml") / "run.toml"
    path.write_text(config_to_toml(cfg))
    assert load_config(path) == cfg


@given(seed=st.integers(0, 2**31 - 1), steps=st.integers(1, 500), key=st.sampled_from(["sead", "env.max_stepz"]))
def test_settings_set_what_they_name_and_refuse_an_unknown_key_in_one_line(seed, steps, key):
    from scanrl.agents.runconfig import load_config, parse_settings, with_settings

    base = load_config("single_3lv_45")
    cfg = with_settings(base, parse_settings([f"seed={seed}", f"env.max_steps={steps}"]))
    assert (cfg.seed, cfg.env.max_steps) == (seed, steps) and cfg.env.frame_stack == base.env.frame_stack
    with pytest.raises(ValueError) as info:
        parse_settings([f"{key}=1"])
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("--set") and key.rsplit(".")[-1] in msg
