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


def run_command(prog: str, parser: argparse.ArgumentParser | Callable[[], argparse.ArgumentParser],
                argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` with ``parser`` (or the parser its factory builds: building one may import
    an extra that is missing) and run the subcommand's ``func(ns)``; its return value is the
    exit status (see the module doc for errors and Ctrl-C)."""
    where = prog
    try:
        if not isinstance(parser, argparse.ArgumentParser):
            parser = parser()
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
