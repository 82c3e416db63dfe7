"""The test session's simulation cache (tests/sim_cache.py) returns what ``simulate`` returns.

``fill_batch`` stores the runs of a vectorized batch; each stored run must equal the lone run of
its seed in every field and array, bit for bit, also for a run stopped by its abort rule (those
are simulated alone: a batch may keep one more sample at an aborted run's end).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import sim_cache


def _assert_same(a: Any, b: Any, where: str = "result") -> None:
    """Every field of two simulator results equal: frames and arrays exactly, NaN == NaN."""
    assert type(a) is type(b), where
    if isinstance(a, pd.DataFrame):
        pd.testing.assert_frame_equal(a, b, check_exact=True, obj=where)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, where
        assert np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"), where
    elif dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            _assert_same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, dict) or hasattr(a, "items"):
        assert list(a) == list(b), where
        for k in a:
            _assert_same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, float) and math.isnan(a):
        assert math.isnan(b), where
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def test_batch_filled_runs_equal_lone_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                           ) -> None:
    from ductam_logs.sim import simulate

    monkeypatch.setenv(sim_cache.ENV, str(tmp_path))
    alone: list[tuple[str, int]] = []

    def lone(scenario: str, mode: str, seed: int, **overrides: Any) -> Any:
        alone.append((scenario, seed))
        return simulate(scenario, mode, seed, **overrides)

    monkeypatch.setattr(sim_cache, "_simulate", lone)
    sim_cache.fill_batch("figure8", "duct", (0, 1), duration_s=2.0)
    sim_cache.fill_batch("crate", "quad", (0,))                 # aborted at the 55 deg kill
    assert alone == [("crate", 0)]                              # only the aborted run alone
    sim_cache.fill_batch("figure8", "duct", (1, 0), duration_s=2.0)   # all cached: no run
    assert alone == [("crate", 0)]
    for scenario, seed, overrides in (("figure8", 0, {"duration_s": 2.0}),
                                      ("figure8", 1, {"duration_s": 2.0}),
                                      ("crate", 0, {})):
        mode = "duct" if scenario == "figure8" else "quad"
        cached = sim_cache.simulate_cached(scenario, mode, seed, **overrides)
        _assert_same(cached, simulate(scenario, mode, seed, **overrides))
    assert alone == [("crate", 0)]                              # the reads above were hits
