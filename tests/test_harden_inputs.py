"""Inputs that used to hang or crash: FIFOs, devices, very deep trees (issue 12 items 5, 8).

The FIFO cases run the command in a child process with a timeout, so a regression fails the
test instead of blocking the suite.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import report_trials as rt

from ductam_logs.campaign import discover
from ductam_logs.errors import ParseError
from ductam_logs.model.trial import Mode
from ductam_logs.parsers.loader import load

ROOT = Path(__file__).resolve().parents[1]
MANIFEST = """name = "t"
task = "figure8"
[[sources]]
path = "{path}"
format = "{fmt}"
"""


def _cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "ductam_logs.cli.main", *args],
                          capture_output=True, text=True, timeout=timeout, env=env, check=False)


needs_fifo = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this OS")


@needs_fifo
def test_fifo_in_a_campaign_tree_is_skipped_not_opened(tmp_path: Path) -> None:
    root = tmp_path / "lab"
    rt.write_trial_dir(rt.figure8(Mode.DUCT, laps=1), root / "f8")
    os.mkfifo(root / "pipe.ulg")
    os.mkfifo(root / "f8" / "pipe.csv")
    proc = _cli("campaign", str(root), "--out", str(tmp_path / "out"), "--format", "html",
                "--no-compare")
    assert proc.returncode == 0, proc.stderr
    assert "1 trials" in proc.stdout
    assert [t.key for t in discover(root)] == ["f8"]
    assert all(p.name != "pipe.csv" for p in discover(root)[0].files)


@needs_fifo
def test_fifo_or_device_as_a_source_is_a_parse_error(tmp_path: Path) -> None:
    trials = []
    for fmt in ("force-csv", "ulog", "vicon-csv"):
        trial = tmp_path / fmt
        trial.mkdir()
        os.mkfifo(trial / "pipe")
        (trial / "trial.toml").write_text(MANIFEST.format(path="pipe", fmt=fmt),
                                          encoding="utf-8")
        trials.append(str(trial))
    proc = _cli("inspect", *trials, "/dev/zero", timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert len(lines) == 4 and all(ln.startswith("error: ") for ln in lines)
    assert sum("is a FIFO" in ln for ln in lines) == 3 and "is a device" in lines[3]
    with pytest.raises(ParseError, match="device"):   # in-process too, now that it cannot block
        load("/dev/zero", format="force-csv")


def test_a_very_deep_tree_is_walked_without_recursion_error(tmp_path: Path) -> None:
    deep = tmp_path / "lab"
    here = deep
    deep.mkdir()
    for _ in range(1100):     # deeper than Python's recursion limit (os.walk recursed)
        here = here / "d"
        here.mkdir()
    try:
        (here / "f8").mkdir()
        (here / "f8" / "trial.toml").write_text('name = "deep"\n', encoding="utf-8")
        (here / "f8" / "notes.md").write_text("x", encoding="utf-8")
        found = discover(deep)
        assert len(found) == 1 and found[0].path == here / "f8"
        assert {p.name for p in found[0].files} == {"trial.toml", "notes.md"}
    finally:   # shutil.rmtree (pytest's clean-up) recurses too: remove bottom-up
        for f in (here / "f8").iterdir():
            f.unlink()
        (here / "f8").rmdir()
        while here != tmp_path:
            here.rmdir()
            here = here.parent
