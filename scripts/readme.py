"""Regenerate the tool-output blocks of README.md from the tool itself.

A block sits between ``<!-- generated:NAME -->`` and ``<!-- /generated:NAME -->``; everything
between the two markers is this script's output, everything outside is prose. The blocks:

* ``inspect``: ``ductam-report inspect ../shared/data/ulog/pyulog_sample.ulg`` (the shared
  pyulog sample; ``../shared/data`` must be there, see its SOURCES.md);
* ``outcomes``: the demo's experiments (``experiments.PAPER_EXPERIMENTS``, seed 0) simulated,
  written to the lab's files and read back (the code path of ``demo`` and ``check``): the
  simulator's truth from each trial's ``ground_truth.json`` beside the tool's own measurement
  (``compute_metrics`` on the written files, the numbers ``ductam-report metrics`` and the
  reports show);
* ``check``: the stdout of ``ductam-report check`` (seeds 0-2), rendered by the check command's
  own table from the same runs (seed 0 of those runs is the outcomes table's).

    PYTHONPATH=. python scripts/readme.py --write          # rewrite the blocks in README.md
    PYTHONPATH=. python scripts/readme.py --check          # exit 1 and a diff if a block is stale
    PYTHONPATH=. python scripts/readme.py --check --only inspect

The simulations take about 2 minutes on 2 cores (``--jobs``). tests/test_readme.py runs the
same functions and fails when the README drifts from the tool.
"""

from __future__ import annotations

import argparse
import contextlib
import difflib
import io
import json
import math
import re
import sys
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: The shared pyulog sample, as the README writes its path (relative to the checkout).
INSPECT_PATH = "../shared/data/ulog/pyulog_sample.ulg"
#: Seeds of ``ductam-report check`` (its default ``--runs 3`` from ``--seed 0``).
CHECK_SEEDS = (0, 1, 2)
BLOCKS = ("inspect", "outcomes", "check")
G0 = 9.80665  # m/s^2: N per kg-f (g-f = N / G0 * 1000)

_BLOCK_RE = re.compile(r"(<!-- generated:(?P<name>[a-z]+)[^>]*-->\n)(?P<body>.*?)"
                       r"(<!-- /generated:(?P=name) -->)", re.DOTALL)

#: Per task, the metrics (catalog names) the outcomes table shows, in this order.
MEASURED: Mapping[str, tuple[str, ...]] = {
    "figure8": ("tracking_rmse_xy_m", "mean_abs_pitch_deg", "max_abs_pitch_deg"),
    "force-rig": ("max_push_force_g", "max_pull_force_g", "equivalent_pitch_push_deg",
                  "max_abs_pitch_deg"),
    "cart": ("time_to_contact_s", "contact_total_s", "object_displacement_m",
             "max_abs_pitch_deg"),
    "door": ("time_to_contact_s", "contact_total_s", "object_rotation_deg", "yaw_change_deg",
             "max_abs_pitch_deg"),
    "drawer": ("time_to_contact_s", "contact_total_s", "object_displacement_m",
               "max_abs_pitch_deg"),
    "crate": ("time_to_contact_s", "contact_total_s", "object_displacement_m",
              "object_rotation_deg", "max_abs_pitch_deg"),
}


@dataclass(frozen=True)
class Run:
    """One seed-0 experiment of the outcomes table: its trial directory and the metrics JSON
    the tool computed from the written files."""

    name: str
    trial_dir: Path
    task: str
    metrics: Mapping[str, Any]


# ------------------------------------------------------------------------------ commands
def command_output(argv: Sequence[str], cwd: Path = ROOT) -> str:
    """stdout of ``ductam-report ARGV`` run in this process with ``cwd`` as working directory.

    Raises:
        RuntimeError: the command exited non-zero (its stderr is in the message).
    """
    from ductam_logs.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    if code != 0:
        raise RuntimeError(f"ductam-report {' '.join(argv)}: exit {code}: {err.getvalue()}")
    return out.getvalue()


def inspect_block(cwd: Path = ROOT) -> str:
    """The ``inspect`` block: the command line and its stdout, fenced."""
    text = command_output(["inspect", INSPECT_PATH], cwd)
    return f"```\n$ ductam-report inspect {INSPECT_PATH}\n{text.rstrip()}\n```\n"


def paper_runs(directory: Path, jobs: int = 2) -> tuple[Any, ...]:
    """Every experiment of the paper with the check's seeds, written under ``directory``
    (``experiments.run_experiments``: simulate -> files -> load -> metrics)."""
    from ductam_logs.experiments import PAPER_EXPERIMENTS, run_experiments

    return run_experiments(PAPER_EXPERIMENTS, seeds=CHECK_SEEDS, directory=directory, jobs=jobs)


def check_block(results: Sequence[Any]) -> str:
    """The ``check`` block: what ``ductam-report check`` prints for these runs (the command's
    own renderer over the command's own evaluation)."""
    from ductam_logs.cli.check_cmd import _table
    from ductam_logs.experiments import observations
    from ductam_logs.metrics.check import evaluate_claims

    bad = [f"{r.experiment.name} seed {r.seed}: {r.error}" for r in results if not r.ok]
    if bad:
        raise RuntimeError("simulated runs failed: " + "; ".join(bad))
    report = evaluate_claims(list(observations(results)))
    return f"```\n$ ductam-report check\n{_table(report)}\n```\n"


# ------------------------------------------------------------------------------ outcomes
def seed0_runs(results: Sequence[Any]) -> list[Run]:
    """The seed-0 runs (the demo's trials), in the demo's order."""
    return [Run(f"{r.experiment.name}-s0", Path(r.trial_dir), r.task, r.metrics)
            for r in results if r.seed == 0]


def _measured(run: Run) -> str:
    from ductam_logs.metrics.catalog import metric, scalar

    parts = []
    for name in MEASURED[run.task]:
        d = metric(name)
        v = scalar(run.metrics, name)
        parts.append(f"{d.label} {d.text(v) if isinstance(v, float) else '-'}")
    return "; ".join(parts)


def _truth(task: str, out: Mapping[str, Any]) -> str:
    """The simulator's own numbers (``ground_truth.json`` ``outcome``), for the same quantities
    as the measured column."""
    contacts = out.get("contacts") or []
    parts = []
    if contacts:
        first = min(float(c["start_s"]) for c in contacts)
        total = sum(float(c["end_s"]) - float(c["start_s"]) for c in contacts)
        parts.append(f"first contact {first:.2f} s, {total:.1f} s in contact")
    if task == "force-rig":
        for key, what in (("max_push_force_n", "push"), ("max_pull_force_n", "pull")):
            if out.get(key) is not None:
                parts.append(f"max {what} {abs(float(out[key])) / G0 * 1e3:.0f} g-f")
    if task in ("cart", "drawer", "crate"):
        parts.append(f"object moved {float(out['object_displacement_m']):.2f} m")
    if task in ("door", "crate"):
        turned = abs(math.degrees(float(out["object_rotation_rad"])))
        parts.append(f"object turned {turned:.0f} deg")
    if task == "door":
        parts.append(f"yaw change {math.degrees(float(out['vehicle_yaw_change_rad'])):.0f} deg")
    parts.append(f"max abs pitch {math.degrees(float(out['max_abs_pitch_rad'])):.1f} deg")
    return "; ".join(parts)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def outcomes_block(runs: Sequence[Run]) -> str:
    """The ``outcomes`` block: one markdown row per demo trial."""
    lines = ["| trial (demo) | task done | truth (`ground_truth.json`) | "
             "measured (`ductam-report metrics`) | why (the simulator's outcome) |",
             "|---|---|---|---|---|"]
    for run in runs:
        truth = json.loads((run.trial_dir / "ground_truth.json").read_text(encoding="utf-8"))
        out = truth["outcome"]
        lines.append(f"| `{run.name}` | {'yes' if out['success'] else 'no'} | "
                     f"{_cell(_truth(run.task, out))} | {_cell(_measured(run))} | "
                     f"{_cell(str(out['reason']))} |")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------ the README
def read_blocks(text: str) -> dict[str, str]:
    """The generated blocks of a README text, by name (the text between the markers)."""
    return {m["name"]: m["body"] for m in _BLOCK_RE.finditer(text)}


def replace_blocks(text: str, blocks: Mapping[str, str]) -> str:
    """``text`` with the body of every block named in ``blocks`` replaced.

    Raises:
        KeyError: a block of ``blocks`` has no markers in ``text``.
    """
    missing = set(blocks) - set(read_blocks(text))
    if missing:
        raise KeyError(f"README has no markers for {sorted(missing)}")

    def sub(m: re.Match[str]) -> str:
        name = m["name"]
        body = blocks.get(name, m["body"])
        return f"{m.group(1)}{body}{m.group(4)}"

    return _BLOCK_RE.sub(sub, text)


def generate(only: Sequence[str], jobs: int) -> dict[str, str]:
    """The fresh body of each block in ``only``."""
    out: dict[str, str] = {}
    if "inspect" in only:
        out["inspect"] = inspect_block()
    if "outcomes" in only or "check" in only:
        with tempfile.TemporaryDirectory(prefix="ductam-readme-") as tmp:
            results = paper_runs(Path(tmp), jobs)
            if "outcomes" in only:
                out["outcomes"] = outcomes_block(seed0_runs(results))
            if "check" in only:
                out["check"] = check_block(results)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--write", action="store_true", help="rewrite the blocks in README.md")
    what.add_argument("--check", action="store_true",
                      help="exit 1 and print a diff when a block differs from the tool's output")
    p.add_argument("--only", default=",".join(BLOCKS), metavar="LIST",
                   help=f"blocks to regenerate (default: {','.join(BLOCKS)})")
    p.add_argument("--jobs", type=int, default=2, help="worker processes for the simulations")
    args = p.parse_args(argv)
    only = [b.strip() for b in args.only.split(",") if b.strip()]
    if not only or set(only) - set(BLOCKS):
        p.error(f"--only: choose from {','.join(BLOCKS)}")
    fresh = generate(only, args.jobs)            # minutes: read the README only afterwards
    text = README.read_text(encoding="utf-8")
    new = replace_blocks(text, fresh)
    if args.write:
        if new != text:
            README.write_text(new, encoding="utf-8")
        print(f"README.md: {', '.join(only)} {'rewritten' if new != text else 'up to date'}")
        return 0
    if new == text:
        print(f"README.md: {', '.join(only)} up to date")
        return 0
    sys.stdout.writelines(difflib.unified_diff(text.splitlines(True), new.splitlines(True),
                                               "README.md", "README.md (tool output)"))
    return 1


if __name__ == "__main__":
    sys.exit(main())
