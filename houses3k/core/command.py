"""How the three commands (``houses3k``, ``scanrl``, ``benchmark``) run a parsed subcommand:
one way to report an error and one set of exit codes.

- a bad input (``ValueError``: config and argument errors, the typed errors of the packages,
  which subclass it) or a file or connection that fails (``OSError``) is one line
  ``PROG COMMAND: error: ...`` on stderr and exit status 2, as argparse's own usage errors;
- Ctrl-C (or SIGTERM where a long job turns it into KeyboardInterrupt) is one line and exit
  status 130, the shell's code for a stop by SIGINT; long jobs have kept what they finished.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

EXIT_ERROR = 2
EXIT_INTERRUPTED = 130


def run_command(prog: str, parser: argparse.ArgumentParser, argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` with ``parser`` and run the subcommand's ``func(ns)``; its return value
    is the exit status (see the module doc for errors and Ctrl-C)."""
    ns = parser.parse_args(argv)
    where = f"{prog} {getattr(ns, 'command', '') or ''}".strip()
    try:
        return int(ns.func(ns) or 0)
    except KeyboardInterrupt as exc:
        why = f" ({exc})" if str(exc) else ""
        print(f"{where}: interrupted{why}; what was finished is kept", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (ValueError, OSError) as exc:
        print(f"{where}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
