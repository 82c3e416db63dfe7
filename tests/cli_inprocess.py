"""The command line run inside the test process: what a user's shell would get from
``ductam-report ARGS`` (exit code, stdout, stderr), without a Python start-up per call.

``run_cli(capsys, *argv, cwd=...)`` calls ``ductam_logs.cli.main.main(argv)`` (the function the
console script and ``python -m ductam_logs.cli.main`` call) and returns a
``subprocess.CompletedProcess``, so a test reads it as it read the subprocess: argparse's
``SystemExit`` (usage mistakes, ``--help``) becomes the exit code, stdout and stderr are what
``capsys`` captured during the call, followed by the warnings the call raised, formatted as
Python prints them under its default filters (pytest would otherwise record them out of
sight: a stray warning on stderr still breaks a "one line on stderr" assertion). An exception
that escapes ``main`` (a traceback a user would see) is not turned into an exit code: it fails
the test.

A few tests keep a real subprocess for the entry point itself (``python -m ...``, ``-c`` with
``sys.exit(main())``): tests/test_inspect_cmd.py, tests/test_cli_errors.py, tests/test_harden_*.
"""

from __future__ import annotations

import contextlib
import subprocess
import warnings
from pathlib import Path

import pytest

from ductam_logs.cli.main import main

#: The categories Python's default warning filters hide (outside ``__main__``).
_IGNORED_BY_DEFAULT = (DeprecationWarning, PendingDeprecationWarning, ImportWarning,
                       ResourceWarning)


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str,
            cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """Exit code, stdout and stderr of ``ductam-report *argv`` run in this process (in ``cwd``
    when given, restored afterwards)."""
    capsys.readouterr()                      # drop what the test printed before
    message = ""
    with (contextlib.chdir(cwd) if cwd is not None else contextlib.nullcontext(),
          warnings.catch_warnings(record=True) as caught):
        warnings.resetwarnings()             # Python's default filters, not pytest's
        for category in _IGNORED_BY_DEFAULT:
            warnings.filterwarnings("ignore", category=category)
        try:
            code = main(list(argv))
        except SystemExit as done:           # argparse: usage errors (2) and --help (0)
            if done.code is None or isinstance(done.code, int):
                code = done.code or 0
            else:                            # sys.exit("text"): Python prints it, exit 1
                code, message = 1, f"{done.code}\n"
    out = capsys.readouterr()
    shown = "".join(warnings.formatwarning(w.message, w.category, w.filename, w.lineno, w.line)
                    for w in caught)
    return subprocess.CompletedProcess(["ductam-report", *argv], code, out.out,
                                       out.err + shown + message)
