"""The typed front door: ``ductam_logs.load(path, *, format=, options=, allow_roots=, jobs=)
-> Trial``."""

from __future__ import annotations

import inspect
import typing
from pathlib import Path

import pandas as pd
import pytest

import ductam_logs
from ductam_logs.errors import ParseError
from ductam_logs.model import Trial, VehicleParams
from ductam_logs.parsers.base import ParseOptions


def test_load_has_a_real_signature() -> None:
    sig = inspect.signature(ductam_logs.load)
    kinds = {name: p.kind for name, p in sig.parameters.items()}
    assert kinds == {"path": inspect.Parameter.POSITIONAL_OR_KEYWORD,
                     "format": inspect.Parameter.KEYWORD_ONLY,
                     "options": inspect.Parameter.KEYWORD_ONLY,
                     "allow_roots": inspect.Parameter.KEYWORD_ONLY,
                     "jobs": inspect.Parameter.KEYWORD_ONLY}
    names = {"Trial": Trial, "ParseOptions": ParseOptions}
    hints = typing.get_type_hints(ductam_logs.load, localns=names)
    assert hints["return"] is Trial
    assert hints["options"] == ParseOptions | None
    with pytest.raises(TypeError):
        ductam_logs.load("x.ulg", "ulog")  # type: ignore[misc]   # keyword-only


def test_load_passes_format_and_options_through(shared_data: Path) -> None:
    ulog = shared_data / "ulog" / "pyulog_sample.ulg"
    sniffed = ductam_logs.load(ulog)
    named = ductam_logs.load(str(ulog), format="ulog",
                             options=ParseOptions(source_id="fcu",
                                                  vehicle=VehicleParams(mass_kg=1.5)))
    assert [s.id for s in named.sources] == ["fcu"]
    assert named.meta.vehicle.mass_kg == 1.5 and sniffed.meta.vehicle.mass_kg == 0.987
    assert [s.kind for s in named.streams] == [s.kind for s in sniffed.streams]
    with pytest.raises(ParseError, match="ulog"):
        ductam_logs.load(ulog, format="vicon-csv")


def test_load_with_two_jobs_gives_the_same_trial(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """``jobs=2`` parses the second and later sources in a forked process: same sources,
    streams (every value), issues and segments as one process."""
    import concurrent.futures
    import threading

    from sim_cache import simulate_cached

    from ductam_logs.sim.writers import write_trial

    pools: list[int] = []

    class Counted(concurrent.futures.ProcessPoolExecutor):
        def __init__(self, *args: typing.Any, **kwargs: typing.Any) -> None:
            pools.append(kwargs["max_workers"])
            super().__init__(*args, **kwargs)

    trial_dir = write_trial(simulate_cached("figure8", "duct", seed=0, duration_s=3.0),
                            tmp_path / "f8")
    one = ductam_logs.load(trial_dir)
    monkeypatch.setattr(concurrent.futures, "ProcessPoolExecutor", Counted)
    single_thread = threading.active_count() == 1   # else the loader stays serial (no fork)
    two = ductam_logs.load(trial_dir, jobs=2)
    assert pools == ([1] if single_thread else [])
    assert len(one.sources) >= 3
    assert two.sources == one.sources
    assert two.issues == one.issues and two.segments == one.segments
    assert [(s.kind, s.body, s.source, s.topic) for s in two.streams] == [
        (s.kind, s.body, s.source, s.topic) for s in one.streams]
    for a, b in zip(one.streams, two.streams, strict=True):
        pd.testing.assert_frame_equal(a.data, b.data, check_exact=True)
