"""The algorithm registry: every list of algorithms reads it, each algorithm's settings live in
its own config section, and the flat configs of before still load to the same run."""
import dataclasses
import inspect
import subprocess
import sys

import pytest

from scanrl.agents import registry
from scanrl.agents.runconfig import TrainConfig, config_to_toml, load_config, parse_settings, with_settings


def test_every_registered_algorithm_has_its_section_and_implementation():
    algos = registry.algorithms()
    assert set(algos) == {"dqn", "ppo", "ddpg"}
    for name, algo in algos.items():
        section = getattr(TrainConfig(), name)
        assert isinstance(section, algo.section)
        impl = algo.module()
        assert isinstance(impl, registry.AlgorithmModule), name
        for fn in ("build", "onnx_head"):   # the Protocol checks names; the arity too
            want = list(inspect.signature(getattr(registry.AlgorithmModule, fn)).parameters)[1:]
            assert list(inspect.signature(getattr(impl, fn)).parameters) == want, (name, fn)
    assert isinstance(registry.get("ddpg").module(), registry.CheckpointingModule)
    assert not isinstance(registry.get("dqn").module(), registry.CheckpointingModule)
    assert registry.names("continuous") == ("ddpg",)
    with pytest.raises(ValueError, match="unknown algorithm 'sac'.*known: dqn, ppo, ddpg"):
        registry.get("sac")


def test_the_command_lines_and_the_protocol_take_their_algorithms_from_the_registry(monkeypatch):
    from benchmark.cli import build_parser
    from benchmark.protocol import budget

    @dataclasses.dataclass
    class ToyConfig:
        rate: float = 0.1

    toy = registry.Algorithm(name="toy", action_space="discrete", section=ToyConfig, implementation="x",
                             saved_key="toy_key", off_policy=False, summary="a toy")
    monkeypatch.setitem(registry._REGISTRY, "toy", toy)
    assert budget("small", algo="toy").algo == "toy"
    assert build_parser().parse_args(["run", "--algo", "toy"]).algo == "toy"
    with pytest.raises(ValueError, match=r"known: dqn, ppo, toy\)"):
        budget("small", algo="sac")
    with pytest.raises(ValueError, match="continuous"):
        registry.register(dataclasses.replace(toy, name="bad", action_space="both"))


def test_a_config_is_checked_without_loading_torch():
    code = ("import sys; from scanrl.agents.runconfig import load_config; load_config('single_continuous_150')"
            ".validate(); print('torch' in sys.modules, 'stable_baselines3' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


def test_flat_keys_of_before_set_their_sections_with_a_note(tmp_path):
    flat = tmp_path / "flat.toml"
    flat.write_text('algo = "ppo"\nppo_n_steps = 32\nppo_learning_rate = 0.001\nlearning_rate = 0.002\n'
                    'actor_lr = 1e-4\ngamma = 0.9\n[env]\naction_space = "discrete"\n')
    with pytest.warns(FutureWarning, match=r"ppo_n_steps -> \[ppo\] n_steps") as caught:
        old = load_config(flat)
    assert len(caught) == 1 and str(flat) in str(caught[0].message)
    nested = tmp_path / "nested.toml"
    nested.write_text('algo = "ppo"\ngamma = 0.9\n[ppo]\nn_steps = 32\nlearning_rate = 0.001\n[dqn]\n'
                      'learning_rate = 0.002\n[ddpg]\nactor_lr = 1e-4\n[env]\naction_space = "discrete"\n')
    new = load_config(nested)
    assert dataclasses.replace(old, name="x") == dataclasses.replace(new, name="x")
    assert (new.ppo.n_steps, new.ppo.learning_rate, new.dqn.learning_rate, new.ddpg.actor_lr) == (32, 1e-3, 2e-3, 1e-4)
    assert new.ppo_n_steps == 32 and new.section() is new.ppo
    # what a run keeps reads back as the same config
    again = tmp_path / "again.toml"
    again.write_text(config_to_toml(new))
    assert load_config(again) == new
    with pytest.warns(FutureWarning):
        assert TrainConfig(ppo_epochs=2).ppo.epochs == 2
    with pytest.raises(TypeError, match="unknown field"):
        TrainConfig(ppo_epoch=2)
    with pytest.raises(AttributeError):
        _ = TrainConfig().ppo_epoch


def test_settings_given_as_key_value_pairs_change_only_what_they_name():
    table = parse_settings(["replay_ratio=0.25", "extractor=nature", "dqn.learning_rate=3e-4"])
    assert table == {"replay_ratio": 0.25, "extractor": "nature", "dqn": {"learning_rate": 3e-4}}
    base = TrainConfig(gamma=0.9)
    cfg = with_settings(base, table)
    assert (cfg.replay_ratio, cfg.extractor, cfg.dqn.learning_rate) == (0.25, "nature", 3e-4)
    # what the table leaves out keeps the base's value, in a section too
    assert cfg.gamma == 0.9 and cfg.dqn.double == base.dqn.double and cfg.env == base.env
    for bad, said in ((["replay_ratio"], "expected KEY=VALUE"), (["no_such=1"], "unknown key"),
                      (["n_envs=1.5"], "n_envs must be int"), (["extractor=wide"], "unknown network")):
        with pytest.raises(ValueError, match=said):
            with_settings(base, parse_settings(bad))


def test_only_the_off_policy_algorithms_are_given_the_replay_settings(monkeypatch):
    from scanrl.agents import train
    from scanrl.agents.off_policy import OffPolicyConfig
    from scanrl.config import EnvConfig

    seen = {}
    for name in registry.names():
        monkeypatch.setattr(registry.get(name).module(), "build",
                            lambda cfg, venv, policy_kwargs, common, name=name: seen.setdefault(name, common))
    replay_keys = {"buffer_size", "batch_size", "learning_starts", "tau", "train_freq", "gradient_steps"}
    for name in registry.names():
        env = {"action_space": registry.get(name).action_space}
        train.build_model(TrainConfig(algo=name, env=EnvConfig(**env)), venv=None)
        assert not replay_keys & set(seen[name]), (name, seen[name])
    # the off-policy ones take them from their own section, at the run's update rate
    kw = OffPolicyConfig(replay_ratio=0.25, batch_size=10).algorithm_kwargs(n_envs=8)
    assert (kw["batch_size"], kw["train_freq"], kw["gradient_steps"]) == (10, (1, "step"), 2)
    assert {a.name for a in registry.algorithms().values() if a.off_policy} == {"dqn", "ddpg"}


def test_every_setup_is_a_file_that_loads_without_deprecated_keys():
    import warnings

    from benchmark.runs.generalist import generalist_config
    from benchmark.runs.setups import setup_table
    from benchmark.runs.study import CANDIDATES, STUDY_FILE
    from scanrl.agents.runconfig import bundled_configs

    with warnings.catch_warnings():
        warnings.simplefilter("error", FutureWarning)   # no flat key left in a shipped setup
        for name in bundled_configs():
            load_config(name).validate()
        cfg = generalist_config("geometry")
        from benchmark.runs.setups import apply_setup
        for name, table in CANDIDATES.items():
            apply_setup(TrainConfig(), table, f"{STUDY_FILE} [{name}]").validate()
    assert (cfg.env.max_steps, cfg.checkpoint_every) == (setup_table("generalist")["env"]["max_steps"], 2000)
    assert CANDIDATES["dqn_paper"]["off_policy"] == {"replay_ratio": 1.0, "batch_size": 10}
    with pytest.raises(ValueError, match=r"study.toml \[x\].*unknown key"):
        apply_setup(TrainConfig(), {"no_such": 1}, f"{STUDY_FILE} [x]")
    with pytest.raises(FileNotFoundError, match="no such benchmark setup .known: generalist, study"):
        setup_table("nope")
