"""Min/max decimation keeps every extremum, the ends and the gaps of a long series."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ductam_logs.model.schema import StreamKind, make_frame
from ductam_logs.reports.decimate import decimate_frame, minmax_indices


def _walk(n: int, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    y = np.cumsum(rng.normal(size=n))
    y[rng.integers(0, n, 20)] += rng.choice([-50.0, 50.0], 20)   # isolated one-sample spikes
    return y


def test_short_series_is_kept_whole() -> None:
    assert np.array_equal(minmax_indices(np.arange(100.0), 2000), np.arange(100))


def test_every_bucket_extremum_and_the_ends_survive() -> None:
    n, max_points = 150_000, 1000
    y = _walk(n)
    idx = minmax_indices(y, max_points)
    assert idx[0] == 0 and idx[-1] == n - 1
    assert np.all(np.diff(idx) > 0)                      # sorted, unique
    assert len(idx) <= max_points + 2
    assert y[idx].max() == y.max() and y[idx].min() == y.min()
    # independent check: the kept points reproduce the min and max of any equal split
    kept = np.zeros(n, dtype=bool)
    kept[idx] = True
    size = int(np.ceil(n / (max_points // 3)))
    for start in range(0, n, size):
        seg = slice(start, min(start + size, n))
        assert y[seg][kept[seg]].max() == y[seg].max()
        assert y[seg][kept[seg]].min() == y[seg].min()


def test_all_columns_keep_their_extrema() -> None:
    n = 50_000
    data = np.c_[_walk(n, 1), _walk(n, 2), np.sin(np.arange(n) / 300.0)]
    idx = minmax_indices(data, 1500)
    for k in range(3):
        assert data[idx, k].max() == data[:, k].max()
        assert data[idx, k].min() == data[:, k].min()
    assert len(idx) < n / 10


def test_gaps_stay_gaps_and_all_nan_buckets_do_not_fail() -> None:
    n = 40_000
    y = _walk(n)
    y[10_000:12_000] = np.nan                            # a mocap occlusion, several buckets long
    idx = minmax_indices(y, 800)
    assert np.isnan(y[idx]).any()                        # the line breaks at the gap
    assert np.nanmax(y[idx]) == np.nanmax(y) and np.nanmin(y[idx]) == np.nanmin(y)


def test_decimate_frame_keeps_t_and_columns() -> None:
    t = np.arange(0, 600, 0.004)                         # 10 minutes at 250 Hz
    frame = make_frame(StreamKind.RPM, t, {"rpm5": _walk(t.size) * 100, "rpm6": np.cos(t)})
    out = decimate_frame(frame, ["rpm5", "rpm6", "not_there"], 2000)
    assert list(out.columns) == ["t", "rpm5", "rpm6"]
    assert out["rpm5"].max() == frame["rpm5"].max()
    assert out["t"].iloc[0] == t[0] and out["t"].iloc[-1] == t[-1]
    assert out["t"].is_monotonic_increasing
    assert isinstance(out, pd.DataFrame) and len(out) <= 2002
