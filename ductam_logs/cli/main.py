"""``ductam-report``: the command line. Thin: argument parsing and exit codes only.

Each subcommand lives in its own module of this package and provides ``add_parser(subparsers)``
(which registers its arguments and sets ``func``) and the function it sets, ``run(args) -> int``.
Known errors (:class:`~ductam_logs.errors.DuctamError`) and operating-system errors on the
files a command reads or writes (:class:`OSError`, exit 2) become one line ``error: WHERE: reason``
on stderr (control characters escaped) and their exit code (2 bad input, 1 check failed);
unknown ones show a traceback.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from ductam_logs import __version__
from ductam_logs.errors import DuctamError, terminal_text

#: Subcommand modules, in the order ``--help`` lists them.
COMMANDS = ("inspect", "simulate", "calibrate", "metrics", "check", "report", "campaign",
            "export", "demo")


class _Parser(argparse.ArgumentParser):
    """An argument parser whose mistakes are one line ``error: ...`` and a hint, exit 2.

    ``add_subparsers`` makes the subcommands' parsers of the same class, so this holds for
    every subcommand; ``--help`` still prints the full usage.
    """

    def error(self, message: str) -> NoReturn:
        print(f"error: {self.prog}: {terminal_text(message)}\n"
              f"(run '{self.prog} --help' for the options)", file=sys.stderr)
        sys.exit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="ductam-report",
        description="DuctAM flight logs to the paper's numbers, figures and checks.",
        epilog="Run 'ductam-report COMMAND --help' for a command's options and examples.",
    )
    parser.add_argument("--version", action="version", version=f"ductam-logs {__version__}")
    verbosity = parser.add_mutually_exclusive_group()
    verbosity.add_argument("-q", "--quiet", action="store_true", help="print only results/errors")
    verbosity.add_argument("-v", "--verbose", action="store_true", help="print more detail")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"ductam_logs.cli.{name}_cmd").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit code.

    ``argv`` None: the process's own command line (the console script, ``python -m``), whose
    interpreter exits on the return: the objects made so far are moved out of the cyclic
    garbage collector's reach first (``gc.freeze``), so that the exit does not collect and free
    them one by one (about 0.3 s of CPU with a campaign's libraries loaded, bench/README.md;
    the operating system takes the memory back at once). Files are closed and streams flushed
    as before; ``atexit`` handlers run. A list (a test, a caller in Python) leaves the
    collector as it is."""
    code = _command(argv)
    if argv is None:
        gc.freeze()
    return code


def _command(argv: Sequence[str] | None) -> int:
    """:func:`main` but the exit's preparation."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except DuctamError as err:
        print(f"error: {terminal_text(err)}", file=sys.stderr)
        return err.exit_code
    except OSError as err:
        # an output or input the command could not create / open (read-only or full disk,
        # a file where a directory should be): one line, exit 2, no traceback
        where = err.filename if err.filename is not None else "output"
        print(f"error: {terminal_text(where)}: {terminal_text(err.strerror or err)}",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
