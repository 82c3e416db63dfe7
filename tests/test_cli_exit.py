"""The command line's exit: ``main()`` on the process's own command line freezes the heap
(``gc.freeze``) so the interpreter's exit does not collect and free it (bench/README.md:
0.4 s of CPU after a ``--jobs 1`` campaign); a caller passing its own arguments (the tests,
a Python program) gets the collector as it was."""

from __future__ import annotations

import gc
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ductam_logs.cli.main import main

ROOT = Path(__file__).resolve().parents[1]


def test_main_on_the_process_argv_freezes_the_heap(monkeypatch: pytest.MonkeyPatch,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    gc.unfreeze()
    try:
        assert main([]) == 2 and gc.get_freeze_count() == 0    # arguments given: untouched
        monkeypatch.setattr(sys, "argv", ["ductam-report"])
        assert main() == 2 and gc.get_freeze_count() > 0       # the program's own: frozen
    finally:
        gc.unfreeze()
    assert "usage: ductam-report" in capsys.readouterr().out


def test_the_program_still_runs_its_exit_handlers_and_flushes() -> None:
    """Frozen, the exit still runs ``atexit`` handlers and flushes buffered output (only the
    collection of the frozen objects is skipped)."""
    code = ("import atexit, sys; from ductam_logs.cli.main import main; "
            "atexit.register(lambda: sys.stdout.write('atexit ran\\n')); "
            "sys.stdout.write('buffered '); sys.exit(main())")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 2
    assert done.stdout.startswith("buffered usage: ductam-report")
    assert done.stdout.endswith("atexit ran\n")
