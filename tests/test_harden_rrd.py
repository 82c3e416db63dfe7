"""A full disk while writing an .rrd (issue 12 item 5): one error line, exit 2, the process ends.

The disk is a real 64 KiB tmpfs mounted in the test (needs root and a kernel that lets this
sandbox mount; skipped with the reason otherwise). The command runs in its own process, so a
process that never exits (the SDK's file sink blocking on its dead writer thread) fails the
test by its timeout instead of hanging the suite.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import report_trials as rt

from ductam_logs.model.trial import Mode

ROOT = Path(__file__).resolve().parents[1]
pytest.importorskip("rerun")


@pytest.fixture
def tiny_disk(tmp_path: Path) -> Iterator[Path]:
    mount = shutil.which("mount")
    if os.geteuid() != 0 or mount is None:
        pytest.skip("mounting a tmpfs needs root and mount(8)")
    disk = tmp_path / "disk"
    disk.mkdir()
    done = subprocess.run([mount, "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(disk)],
                          capture_output=True, text=True, check=False)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", str(disk)], check=False)


def test_full_disk_while_writing_a_recording(tmp_path: Path, tiny_disk: Path) -> None:
    trial = rt.write_trial_dir(rt.figure8(Mode.DUCT, laps=1), tmp_path / "t")
    out = tiny_disk / "out"
    code = ("import sys; from ductam_logs.cli.main import main; "
            f"sys.exit(main(['report', {str(trial)!r}, '--out', {str(out)!r}, "
            "'--format', 'rerun']))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=240, env={**os.environ, "PYTHONPATH": str(ROOT)}, check=False)
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
    assert done.stderr.startswith(f"error: {out}/") and ".rrd" in done.stderr
    assert "No space left on device" in done.stderr
    assert list(out.iterdir()) == []          # neither the .rrd nor its temporary file
