"""A campaign survives what a cluster does (issue 12 item 9 and "Beyond").

A worker killed mid-call fails that call only; SIGKILL of the campaign's parent leaves no
worker behind; progress is saved per trial so a re-run redoes only the unfinished ones; the
temporary files of a killed run are removed by the next run.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import report_trials as rt

from ductam_logs.atomic import temp_prefix
from ductam_logs.campaign import (
    STATE_FILE,
    CampaignOptions,
    remove_stale_temp_files,
    run_campaign,
    run_parallel,
)
from ductam_logs.errors import ReportError
from ductam_logs.model.trial import Mode

ROOT = Path(__file__).resolve().parents[1]


def _killer_calls() -> list[tuple[object, tuple[int, ...]]]:
    """Six cheap calls; the third kills the worker process that runs it (as SIGKILL would)."""
    calls: list[tuple[object, tuple[int, ...]]] = [(abs, (-i,)) for i in range(6)]
    calls[2] = (os._exit, (9,))
    return calls


def test_a_worker_killed_mid_call_fails_that_call_only() -> None:
    results = dict(run_parallel(_killer_calls(), jobs=2, scheduler=None))  # type: ignore[arg-type]
    assert sorted(results) == list(range(6))
    assert isinstance(results[2], ReportError) and "died" in str(results[2])
    assert {i: r for i, r in results.items() if i != 2} == {0: 0, 1: 1, 3: 3, 4: 4, 5: 5}


def test_stale_temp_files_of_dead_writers_are_removed(tmp_path: Path) -> None:
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait(timeout=60)
    mine = tmp_path / f"{temp_prefix('a.html')}x1y2.tmp"
    stale = tmp_path / mine.name.replace(f"-{os.getpid()}.", f"-{dead.pid}.")
    foreign = tmp_path / f".b.rrd.otherhost-{dead.pid}.zz.tmp"
    keep = tmp_path / "a.html"
    for p in (mine, stale, foreign, keep):
        p.write_text("x", encoding="utf-8")
    assert remove_stale_temp_files(tmp_path) == 1
    assert not stale.exists() and mine.exists() and foreign.exists() and keep.exists()


def _children(pid: int) -> set[int]:
    out = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.add(int(stat.parent.name))
    return out


def _running(pid: int) -> bool:
    """The process exists and is not a zombie (exited, not yet reaped)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_sigkill_of_the_parent_then_a_rerun_redoes_only_unfinished_trials(
        tmp_path: Path) -> None:
    root = tmp_path / "lab"
    for i in range(5):
        rt.write_trial_dir(rt.figure8(Mode.DUCT, laps=1, offset_m=0.01 * i), root / f"t{i}")
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "ductam_logs.cli.main", "-q", "campaign", str(root), "--out",
         str(out), "--format", "html", "--no-compare", "--jobs", "2"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: set[int] = set()
    try:
        deadline = time.monotonic() + 240
        done = 0
        while time.monotonic() < deadline and proc.poll() is None:
            workers |= _children(proc.pid)
            try:
                done = len(json.loads((out / STATE_FILE).read_text())["trials"])
            except (OSError, ValueError, KeyError):
                done = 0
            if done >= 1:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the campaign finished before it could be killed"
        assert 1 <= done < 5
        workers |= _children(proc.pid)
        assert workers, "no worker processes seen"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        # a worker that exited is a zombie until whoever inherited it reaps it (under a
        # subreaper such as bench/tree_cpu.py: only when the command ends), so the wait ends
        # when none is running, as the assertion counts them
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and any(_running(w) for w in workers):
            time.sleep(0.1)
        alive = [w for w in workers if _running(w)]
        assert not alive, f"workers outlived the killed campaign: {alive}"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
    stale = out / f"{temp_prefix('t0.html')}zz.tmp"
    stale.write_text("half a page", encoding="utf-8")
    stale = stale.rename(out / stale.name.replace(f"-{os.getpid()}.", f"-{proc.pid}."))
    result = run_campaign(root, CampaignOptions(out, ("html",), compare=False))
    assert result.reused >= 1 and result.redone == 5 - result.reused
    assert all(o.ok for o in result.outcomes)
    assert not stale.exists()
