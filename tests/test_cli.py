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
        monkeypatch.setattr(cli, "build_parser", lambda: parser)
        return cli.main([command])

    assert run(ValueError("bad.toml: key x")) == 2
    assert capsys.readouterr().err == f"{prog} {command}: error: bad.toml: key x\n"
    assert run(FileNotFoundError(2, "No such file or directory", "gone.json")) == 2
    assert "error: [Errno 2] No such file or directory: 'gone.json'" in capsys.readouterr().err
    assert run(KeyboardInterrupt()) == 130
    assert capsys.readouterr().err == f"{prog} {command}: interrupted; what was finished is kept\n"


@pytest.mark.parametrize("prog", ["houses3k", "scanrl", "benchmark"])
def test_version_names_the_package_generator_dataset_and_protocol(prog, capsys):
    import importlib

    from houses3k.core.release import RELEASED_DATASET
    from houses3k.core.version import GENERATOR_VERSION, PROTOCOL_VERSION, __version__

    with pytest.raises(SystemExit) as done:
        importlib.import_module(f"{prog}.cli").main(["--version"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert out == (f"{prog} {__version__} (generator {GENERATOR_VERSION}, dataset "
                   f"{RELEASED_DATASET['dataset_hash'][:16]}, benchmark protocol {PROTOCOL_VERSION})\n")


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
