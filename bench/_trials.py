"""Simulated trials shared by the benchmark scripts (run as ``python bench/<name>.py``)."""

from __future__ import annotations

import shutil
from pathlib import Path


def figure8_trials(root: Path, count: int) -> Path:
    """``count`` simulated figure-8 trials (half duct, half quad, seeds from 0) in ``root``;
    kept and reused while ``root`` holds at least ``count`` trials. Written into a sibling
    ``.tmp`` directory first, so an interrupted run leaves no partial cache."""
    if root.is_dir() and len(list(root.glob("*/trial.toml"))) >= count:
        return root
    from ductam_logs.sim import simulate_batch
    from ductam_logs.sim.writers import write_trial

    print(f"simulating {count} trials into {root} (once; cached) ...", flush=True)
    shutil.rmtree(root, ignore_errors=True)
    tmp = root.with_name(root.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    half = count // 2
    for mode in ("duct", "quad"):
        batch = simulate_batch("figure8", mode, range(half))
        for seed, result in zip(range(half), batch.results, strict=True):
            write_trial(result, tmp / f"figure8-{mode}-s{seed}")
    tmp.rename(root)
    return root
