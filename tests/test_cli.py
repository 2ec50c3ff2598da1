"""What the three commands share: one line and exit status 2 for an error, 130 for Ctrl-C."""
import argparse

import pytest


@pytest.mark.parametrize("prog", ["houses3k", "scanrl", "benchmark"])
def test_the_three_commands_report_errors_and_ctrl_c_alike(prog, tmp_path, capsys, monkeypatch):
    import importlib

    cli = importlib.import_module(f"{prog}.cli")
    parser = cli.build_parser()
    command = next(a for a in parser._subparsers._group_actions[0].choices)   # any subcommand will do

    def run(exc):
        def fail(ns):
            raise exc

        monkeypatch.setattr(parser, "parse_args", lambda argv: argparse.Namespace(command=command, func=fail))
        monkeypatch.setattr(cli, "build_parser", lambda argv=None: parser)   # the factory takes the arguments
        return cli.main([command])

    assert run(ValueError("bad.toml: key x")) == 2
    assert capsys.readouterr().err == f"{prog} {command}: error: bad.toml: key x\n"
    assert run(FileNotFoundError(2, "No such file or directory", "gone.json")) == 2
    assert "error: [Errno 2] No such file or directory: 'gone.json'" in capsys.readouterr().err
    assert run(KeyboardInterrupt()) == 130
    assert capsys.readouterr().err == f"{prog} {command}: interrupted; what was finished is kept\n"


@pytest.mark.parametrize("prog", ["houses3k", "scanrl", "benchmark"])
def test_version_names_the_package_generator_dataset_and_for_benchmark_the_protocol(prog, capsys):
    import importlib

    from benchmark.protocol import PROTOCOL_VERSION
    from groundwork.version import __version__
    from houses3k.release import RELEASED_DATASET
    from houses3k.version import GENERATOR_VERSION

    with pytest.raises(SystemExit) as done:
        importlib.import_module(f"{prog}.cli").main(["--version"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    protocol = f", benchmark protocol {PROTOCOL_VERSION}" if prog == "benchmark" else ""
    assert out == (f"{prog} {__version__} (generator {GENERATOR_VERSION}, dataset "
                   f"{RELEASED_DATASET['dataset_hash'][:16]}{protocol})\n")


def test_benchmark_submit_reads_the_card_beside_the_file(tmp_path, capsys):
    import json

    from benchmark.cli import main

    onnx = tmp_path / "mine.onnx"
    onnx.write_bytes(b"not read: the card is checked first")
    (tmp_path / "mine.json").write_text(json.dumps({"env": {"action_space": "continuous"}, "action_space": "continuous",
                                                    "observation": "(N, 6, 84, 84) uint8"}))
    assert main(["submit", str(onnx), "--name", "mine", "--track", "geometry", "--db", str(tmp_path / "db")]) == 2
    err = capsys.readouterr().err
    assert "mine.json: the card says continuous actions" in err and "score discrete policies" in err
    assert not (tmp_path / "db").exists()


def test_the_fixes_met_on_the_way(tmp_path, capsys, monkeypatch):
    from benchmark.cli import main as benchmark_main
    from houses3k.cli import main as houses3k_main

    monkeypatch.chdir(tmp_path)   # no default database here
    assert benchmark_main(["leaderboard"]) == 2 and benchmark_main(["token", "add", "alice"]) == 2
    assert "no leaderboard database at results/leaderboard/leaderboard.sqlite" in capsys.readouterr().err
    assert not (tmp_path / "results").exists()
    assert benchmark_main(["splits"]) == 0
    out = capsys.readouterr().out
    assert "225/25 in each of 12 batches, 2,700/300 in all" in out and "gennbv    v1: train/test 256/50 in all" in out
    (tmp_path / "pics").mkdir()
    assert houses3k_main(["show", "BAT1_SETA_HOUSE2", "--out", "pics", "--width", "80", "--height", "60"]) == 0
    assert (tmp_path / "pics" / "BAT1_SETA_HOUSE2.png").stat().st_size > 0


def test_every_flag_says_its_default():
    from houses3k.cli import build_parser as houses3k_parser

    gen = houses3k_parser()._subparsers._group_actions[0].choices["generate"]
    ray = next(a for a in gen._actions if "--ray-address" in a.option_strings)
    assert ray.help == "Ray cluster address (default: a local Ray instance)"
    import importlib

    for prog in ("houses3k", "scanrl", "benchmark"):
        parser = importlib.import_module(f"{prog}.cli").build_parser()
        for name, sub in parser._subparsers._group_actions[0].choices.items():
            text = sub._get_formatter()
            for a in sub._actions:
                has_default = a.default is not None and a.default is not argparse.SUPPRESS \
                    and not isinstance(a.default, bool) and not a.required and a.option_strings
                if has_default:
                    assert "default" in text._get_help_string(a), f"{prog} {name} {a.option_strings[0]}"


def test_a_missing_extra_is_named_in_one_line(capsys, monkeypatch):
    from pathlib import Path

    import tomllib

    from groundwork.command import run_command
    from groundwork.extras import EXTRAS_OF_MODULE

    def needs_torch(ns):
        raise ModuleNotFoundError("No module named 'torch'", name="torch")

    parser = argparse.ArgumentParser()
    parser.set_defaults(func=needs_torch, command="train")
    assert run_command("scanrl", parser, []) == 2
    assert capsys.readouterr().err == ("scanrl train: error: this needs the [rl] extra (torch is not installed): "
                                       "pip install 'houses3k[rl]' (or [all])\n")

    def a_bug(ns):
        raise ModuleNotFoundError("No module named 'scanrl.nothing'", name="scanrl.nothing")

    parser.set_defaults(func=a_bug)
    with pytest.raises(ModuleNotFoundError):   # not an extra: a bug, shown as one
        run_command("scanrl", parser, [])
    extras = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())["project"]
    declared = set(extras["optional-dependencies"])
    assert {e for es in EXTRAS_OF_MODULE.values() for e in es} <= declared
    base = " ".join(extras["dependencies"])
    assert not any(m in base for m in ("torch", "gymnasium", "pycolmap", "fastapi", "open3d"))


@pytest.mark.parametrize("prog", ["houses3k", "scanrl", "benchmark"])
def test_help_builds_no_subcommand_and_loads_no_heavy_library(prog):
    import subprocess
    import sys

    heavy = ("torch", "stable_baselines3", "trimesh", "manifold3d", "open3d", "pycolmap", "fastapi", "onnxruntime",
             "matplotlib", "numba")
    code = (f"import sys\nimport {prog}.cli as c\ntry:\n    c.main(['--help'])\nexcept SystemExit:\n    pass\n"
            f"print('loaded:', sorted(m for m in {heavy!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().endswith("loaded: []"), out[-300:]
    assert "usage:" in out   # the subcommands are still listed, with their help


def test_the_experiments_scanrl_help_names_are_the_registry_s():
    from scanrl.cli import EXPERIMENT_NAMES
    from scanrl.experiments import EXPERIMENTS

    assert EXPERIMENT_NAMES == EXPERIMENTS


def test_benchmark_tracks_says_which_env_each_track_scores_in(capsys):
    import json

    from benchmark.cli import main
    from benchmark.protocol import Protocol

    assert main(["tracks", "--json"]) == 0
    docs = {d["track"]: d for d in json.loads(capsys.readouterr().out)}
    p = Protocol()
    assert set(docs) == {"geometry", "random", "gennbv", "hidden", "outside"}
    assert (docs["geometry"]["houses"], docs["geometry"]["max_episode_steps"]) == (300, p.eval_steps)
    assert "0.87 on batches 7, 8, 10" in docs["geometry"]["terminal_coverage"]
    assert docs["gennbv"]["max_episode_steps"] == p.gennbv_steps and docs["gennbv"]["env"]["terminal_coverage"] == 1.0
    assert docs["hidden"]["houses"] == 60   # described without the operator's seed
    assert docs["outside"]["houses"] == 51 and docs["outside"]["terminal_coverage"] == "0.96"
    assert main(["tracks"]) == 0
    assert "gymnasium.make('ScanRL-v0', max_episode_steps=50" in capsys.readouterr().out


@pytest.mark.slow
def test_a_quick_local_score_with_the_baselines_on_the_same_houses(tmp_path, capsys):
    from benchmark.cli import main
    from tests.benchmark.onnx_models import constant_policy

    db = tmp_path / "quick.sqlite"
    onnx = constant_policy(tmp_path / "mine.onnx", 0)
    assert main(["submit", str(onnx), "--name", "mine", "--track", "gennbv", "--max-houses", "1", "--db", str(db),
                 "--workers", "1", "--baselines", "circ27"]) == 0
    out = capsys.readouterr().out
    assert "mine" in out and "circ27" in out
