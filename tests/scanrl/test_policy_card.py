"""A policy file carries its env: scanrl export writes the card, scanrl eval reads it, an ONNX
without one is scored only when asked to, and a card's env builds an env from a dict."""
import dataclasses
import json

import gymnasium as gym
import numpy as np
import pytest

from scanrl.agents.runconfig import TrainConfig, config_to_toml
from scanrl.cli import main as scanrl_main
from scanrl.config import EnvConfig

# a small env other than the default, so reading it back is seen: 2 distance levels, 22.5 degrees
SMALL = EnvConfig(distance_levels=(100.0, 125.0), azimuth_step_deg=22.5, max_steps=10, depth_width=80,
                  depth_height=60)


def _run_dir_with_untrained_policy(tmp_path):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from scanrl.agents.train import build_model, make_env

    cfg = TrainConfig(name="tiny", house="BAT1_SETA_HOUSE3", n_envs=1, processes=1, learning_starts=32,
                      buffer_size=500, extractor="light", env=SMALL)
    run = tmp_path / "runs" / "tiny"
    run.mkdir(parents=True)
    (run / "config.toml").write_text(config_to_toml(cfg))
    build_model(cfg, DummyVecEnv([lambda: make_env(cfg)])).save(run / "policy.zip")
    return cfg, run / "policy.zip"


def test_export_writes_the_card_and_eval_scores_in_its_env(tmp_path, capsys):
    cfg, policy = _run_dir_with_untrained_policy(tmp_path)
    onnx = tmp_path / "out" / "tiny.onnx"
    assert scanrl_main(["export", str(policy), "--onnx", str(onnx)]) == 0
    card = json.loads(onnx.with_suffix(".json").read_text())
    assert card["file"] == "tiny.onnx" and card["algorithm"] == "dqn" and card["action_space"] == "discrete"
    assert card["training"]["run"] == "tiny" and card["versions"]["generator"] and card["dataset_hash"]
    assert EnvConfig.from_card(onnx) == cfg.env
    from scanrl.agents.policy_file import load_policy
    from scanrl.cli import _eval_env, build_parser

    env = _eval_env(build_parser().parse_args(["eval", str(onnx)]), load_policy(onnx))
    assert env.cfg == cfg.env   # the card's env, not the bundled default's
    capsys.readouterr()
    assert scanrl_main(["eval", str(onnx), "--max-steps", "2", "--house", "BAT1_SETA_HOUSE3"]) == 0
    assert "episode 0: BAT1_SETA_HOUSE3" in capsys.readouterr().out

    onnx.with_suffix(".json").unlink()   # an ONNX alone: no silent default env
    assert scanrl_main(["eval", str(onnx), "--max-steps", "2"]) == 2
    err = capsys.readouterr().err
    assert "tiny.onnx: no card beside it (tiny.json" in err and "--default-env" in err
    assert scanrl_main(["eval", str(onnx), "--max-steps", "2", "--default-env", "--house", "BAT1_SETA_HOUSE3"]) == 0
    assert "episode 0: BAT1_SETA_HOUSE3" in capsys.readouterr().out


def test_a_card_env_builds_an_env_from_a_dict_and_a_bad_one_names_every_problem(tmp_path):
    shipped = EnvConfig.from_card("assets/policies/scanrl_geometry.onnx")
    as_dict = json.loads(json.dumps(dataclasses.asdict(shipped)))   # tuples as lists, as in a card
    env = gym.make("ScanRL-v0", config=as_dict, house="BAT1_SETA_HOUSE3", target_store=None).unwrapped
    assert env.cfg == shipped and env.observation_space.shape == (6, 84, 84)
    with pytest.raises(ValueError, match="build a config from a dict .* EnvConfig.from_dict"):
        EnvConfig(**as_dict)
    with pytest.raises(ValueError) as bad:
        EnvConfig.from_dict({"max_steps": "many", "colour": 1, "tsdf": {"voxel": "big"}}, "card.json env")
    assert "3 problems" in str(bad.value)
    for part in ("unknown key(s) colour", "max_steps must be int", "card.json env [tsdf]: voxel must be float"):
        assert part in str(bad.value)


def test_a_policy_is_named_by_its_weights_whatever_bytes_its_export_wrote(tmp_path):
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    from scanrl.agents.policy_file import PolicyFileError, policy_digest, weights_digest

    def model(path, w, *, node_name, producer, extra_constant=False):
        nodes = [helper.make_node("MatMul", ["obs", "w"], ["action"], name=node_name)]
        graph = helper.make_graph(nodes, "g", [helper.make_tensor_value_info("obs", TensorProto.FLOAT, [1, 2])],
                                  [helper.make_tensor_value_info("action", TensorProto.FLOAT, [1, 2])],
                                  [numpy_helper.from_array(w, "w")])
        m = helper.make_model(graph, producer_name=producer)
        onnx.save(m, str(path))
        return path

    w = np.arange(4, dtype=np.float32).reshape(2, 2)
    a = model(tmp_path / "a.onnx", w, node_name="mm_0", producer="exporter 1")
    b = model(tmp_path / "b.onnx", w, node_name="node_MatMul_7", producer="exporter 2")
    c = model(tmp_path / "c.onnx", w + 1e-3, node_name="mm_0", producer="exporter 1")
    assert policy_digest(a) != policy_digest(b) and weights_digest(a) == weights_digest(b)
    assert weights_digest(a) != weights_digest(c)
    (tmp_path / "bad.onnx").write_bytes(b"not a model")
    with pytest.raises(PolicyFileError, match="bad.onnx: not an ONNX model"):
        weights_digest(tmp_path / "bad.onnx")


def test_export_of_a_plain_model_writes_nothing_unless_it_can_card_it(tmp_path, capsys):
    cfg, policy = _run_dir_with_untrained_policy(tmp_path)
    plain = tmp_path / "elsewhere" / "model.zip"   # an SB3 model outside any run directory
    plain.parent.mkdir()
    plain.write_bytes(policy.read_bytes())
    onnx = tmp_path / "out" / "m.onnx"
    assert scanrl_main(["export", str(plain), "--onnx", str(onnx)]) == 2
    err = capsys.readouterr().err
    assert "model.zip: no config.toml in its run directory" in err and "--env CONFIG" in err and "--no-card" in err
    assert not onnx.parent.exists() or not list(onnx.parent.iterdir())   # nothing half written
    config = tmp_path / "trained_with.toml"
    config.write_text(config_to_toml(cfg))
    assert scanrl_main(["export", str(plain), "--onnx", str(onnx), "--env", str(config), "--no-card"]) == 2
    assert not onnx.exists()
    assert scanrl_main(["export", str(plain), "--onnx", str(onnx), "--env", str(config)]) == 0
    assert EnvConfig.from_card(onnx) == cfg.env
    card = json.loads(onnx.with_suffix(".json").read_text())
    assert (card["file"], card["name"]) == ("m.onnx", "m") and "training" not in card
    from scanrl.agents.policy_file import policy_digest

    assert card["sha256"] == policy_digest(onnx)
