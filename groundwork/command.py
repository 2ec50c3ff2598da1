"""How the three commands (``houses3k``, ``scanrl``, ``benchmark``) run a parsed subcommand:
one way to report an error and one set of exit codes.

- a bad input (``ValueError``: config and argument errors, the typed errors of the packages,
  which subclass it) or a file or connection that fails (``OSError``) is one line
  ``PROG COMMAND: error: ...`` on stderr and exit status 2, as argparse's own usage errors;
- a module of an extra that is not installed (``pip install 'houses3k[rl]'``) is one line naming
  the extra, exit status 2;
- Ctrl-C (or SIGTERM where a long job turns it into KeyboardInterrupt) is one line and exit
  status 130, the shell's code for a stop by SIGINT; long jobs have kept what they finished.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from groundwork.cliargs import CommandParser
from groundwork.extras import missing_extra
from groundwork.version import __version__

EXIT_ERROR = 2
EXIT_INTERRUPTED = 130


def version_text(prog: str, details: Callable[[], str]) -> str:
    """What ``PROG --version`` prints: the package's version, then what ``details()`` names
    (each command names the versions of its own layer and those below it)."""
    return f"{prog} {__version__} ({details()})"


class _Version(argparse.Action):
    """Prints :func:`version_text` on one line (argparse's own version action wraps it)."""

    def __init__(self, option_strings, details, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)
        self.details = details

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_text(parser.prog.split()[0], self.details))
        parser.exit()


def add_version(parser: argparse.ArgumentParser, prog: str, details: Callable[[], str]) -> None:
    """``--version``: the package's version and ``details()``, then exit 0."""
    parser.add_argument("--version", action=_Version, details=details, help=f"print {prog}'s versions and exit")


def command_parser(prog: str, description: str, version_details: Callable[[], str]):
    """A command's parser (its help texts with their defaults, ``--version`` naming the package
    and ``version_details()``) and the subparsers its subcommands are added to, one of which is
    required."""
    parser = CommandParser(prog=prog, description=description)
    add_version(parser, prog, version_details)
    return parser, parser.add_subparsers(dest="command", required=True)


@dataclass(frozen=True)
class Subcommand:
    """One subcommand of a command: its name, its one-line help, and ``add(parser)``, which gives
    its parser its options and ``func`` (and may import what its defaults need)."""

    name: str
    help: str
    add: Callable[[argparse.ArgumentParser], None]


def add_subcommands(sub, commands: Sequence[Subcommand], argv: Sequence[str] | None = None) -> None:
    """A parser for each of ``commands`` under ``sub``. With ``argv``, only the subcommand it names
    gets its options; the others keep their name and help (what ``PROG --help`` lists), so that
    building the parser imports only what the subcommand that runs needs. Without, all of them."""
    only = None if argv is None else next((a for a in argv if not a.startswith("-")), "")
    for c in commands:
        parser = sub.add_parser(c.name, help=c.help)
        if only is None or c.name == only:
            c.add(parser)


def run_command(prog: str, parser: argparse.ArgumentParser | Callable[[list[str]], argparse.ArgumentParser],
                argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` (default: the process's arguments) with ``parser``, or with the parser its
    factory builds for ``argv`` (building one may import an extra that is missing; a factory may
    build only the subcommand ``argv`` names), and run the subcommand's ``func(ns)``; its return
    value is the exit status (see the module doc for errors and Ctrl-C)."""
    where = prog
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if not isinstance(parser, argparse.ArgumentParser):
            parser = parser(argv)
        ns = parser.parse_args(argv)
        where = f"{prog} {getattr(ns, 'command', '') or ''}".strip()
        return int(ns.func(ns) or 0)
    except ModuleNotFoundError as exc:
        line = missing_extra(exc)
        if line is None:
            raise
        print(f"{where}: error: {line}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt as exc:
        why = f" ({exc})" if str(exc) else ""
        print(f"{where}: interrupted{why}; what was finished is kept", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (ValueError, OSError) as exc:
        print(f"{where}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
