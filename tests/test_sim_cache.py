"""The test session's simulation cache (tests/sim_cache.py) returns what ``simulate`` returns.

``fill_batch`` stores the runs of a vectorized batch; each stored run must equal the lone run of
its seed in every field and array, bit for bit, also for a run stopped by its abort rule.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import sim_cache
from sim_compare import assert_same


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
    sim_cache.fill_batch("figure8", "duct", (1, 0), duration_s=2.0)   # all cached: no run
    for scenario, seed, overrides in (("figure8", 0, {"duration_s": 2.0}),
                                      ("figure8", 1, {"duration_s": 2.0}),
                                      ("crate", 0, {})):
        mode = "duct" if scenario == "figure8" else "quad"
        cached = sim_cache.simulate_cached(scenario, mode, seed, **overrides)
        assert_same(cached, simulate(scenario, mode, seed, **overrides))
    assert alone == []                    # every run came from a batch; the reads were hits
