"""The command line's mistakes as a user sees them: one short line, exit 2.

The first test runs the command as a subprocess (``python -c`` with ``sys.exit(main())``, the
entry point itself); the others call the same ``main`` in this process (tests/cli_inprocess.py:
exit code, stdout and stderr as the subprocess gave them, argparse's exits included).

Issue 15 item 16: ``campaign`` on a directory without trials, argparse mistakes, an unknown
``simulate --set`` name and ``campaign --help``'s account of where it writes.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from cli_inprocess import run_cli

ROOT = Path(__file__).resolve().parents[1]


def _run(*argv: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    code = "import sys; from ductam_logs.cli.main import main; sys.exit(main())"
    return subprocess.run([sys.executable, "-c", code, *argv], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120, check=False)


def test_campaign_on_a_directory_without_trials_is_an_error(tmp_path: Path) -> None:
    root = tmp_path / "lab"
    root.mkdir()
    (root / "notes.txt").write_text("not a log\n")
    out = tmp_path / "reports"
    proc = _run("campaign", str(root), "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr == (f"error: {root}: no trials found (looked for trial.toml, logs, "
                           "bag directories)\n")
    assert "Traceback" not in proc.stderr and not out.exists()


@pytest.mark.parametrize("argv", [
    ("report",),                                 # required arguments missing
    ("report", "x.ulg", "--out", "o", "--bogus"),  # unknown option
    ("campaign", "lab", "--out", "o", "--jobs", "two"),  # bad type
    ("frobnicate",),                             # unknown command
])
def test_argparse_mistakes_are_one_line_and_a_hint(argv: tuple[str, ...], tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    proc = run_cli(capsys, *argv, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert len(lines) <= 2 and lines[0].startswith("error: ductam-report")
    assert "usage:" not in proc.stderr
    assert lines[-1].endswith("--help' for the options)")


def test_help_still_prints_the_usage(tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    proc = run_cli(capsys, "campaign", "--help", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout.startswith("usage: ductam-report campaign")
    text = " ".join(proc.stdout.split())
    assert "writes DIR/index.html" not in text
    assert "writes into --out (never into DIR): index.html" in text


def test_unknown_set_name_is_one_short_line_with_close_matches(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    proc = run_cli(capsys, "simulate", "figure8", "--mode", "duct", "--set",
                   "gust_force_std=0.3", "--out", str(tmp_path / "x"), cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and len(proc.stderr) < 250
    assert proc.stderr.startswith("error: gust_force_std: unknown simulator parameter; close: ")
    assert "disturbances.gust_force_std_n" in proc.stderr
    assert "mass_kg" not in proc.stderr  # not the list of every parameter
    assert not (tmp_path / "x").exists()
