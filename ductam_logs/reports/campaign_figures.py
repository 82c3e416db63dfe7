"""Paper-style figures of a campaign: one per key metric, the trials' values by group.

Each figure is a box plot per group (median, quartiles, whiskers at 1.5 IQR) with every trial's
value drawn over it as a jittered point (deterministic jitter), in the catalog unit with the
catalog label; written as ``figures/<metric>.pdf`` and ``.svg`` (vector, fonts as text in the
SVG). Groups without a value are left out; a metric no group has is not drawn. matplotlib is
used through :class:`matplotlib.figure.Figure` (no pyplot, no global state).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ductam_logs.metrics.catalog import MetricDef
from ductam_logs.atomic import write_atomic
from ductam_logs.reports.escape import mpl_text

if TYPE_CHECKING:
    from ductam_logs.reports.campaign_stats import GroupedTable

__all__ = ["FORMATS", "write_metric_figures"]

#: File formats of every figure.
FORMATS = ("pdf", "svg")


def _values(grouped: GroupedTable, d: MetricDef) -> list[tuple[str, np.ndarray]]:
    import pandas as pd

    out = []
    for name in grouped.groups:
        rows = grouped.members(name)
        col = f"m.{d.name}"
        if rows.empty or col not in rows.columns:
            continue
        v = pd.to_numeric(rows[col], errors="coerce").to_numpy(float)
        v = v[np.isfinite(v)]
        if v.size:
            out.append((name, v))
    return out


def _draw(d: MetricDef, data: Sequence[tuple[str, np.ndarray]]) -> Any:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(max(3.4, 0.75 * len(data) + 1.2), 2.8), dpi=100)
    ax = fig.add_subplot(1, 1, 1)
    ax.boxplot([v for _, v in data], widths=0.5, showfliers=False,
               medianprops={"color": "black"})
    rng = np.random.default_rng(0)
    for i, (_, v) in enumerate(data, start=1):
        ax.plot(i + rng.uniform(-0.12, 0.12, v.size), v, "o", ms=3.5, alpha=0.75,
                color="tab:blue" if "duct" in data[i - 1][0] else "tab:orange")
    ax.set_xticks(range(1, len(data) + 1), [mpl_text(n, 40) for n, _ in data],
                  rotation=20 if len(data) > 3 else 0, ha="right" if len(data) > 3 else "center")
    ax.set_ylabel(mpl_text(f"{d.label} ({d.unit})" if d.unit else d.label))
    ax.grid(axis="y", alpha=0.3)
    fig.subplots_adjust(left=0.18, right=0.97, top=0.95, bottom=0.22 if len(data) > 3 else 0.14)
    return fig


def _saver(fig: Any, fmt: str) -> Callable[[Path], None]:
    """A writer of ``fig`` as ``fmt`` (no creation date: the same figure gives the same file)."""
    meta = {"CreationDate": None} if fmt == "pdf" else {"Date": None}

    def save(tmp: Path) -> None:
        fig.savefig(tmp, format=fmt, metadata=meta, bbox_inches="tight")
    return save


def write_metric_figures(out_dir: Path, grouped: GroupedTable,
                         metrics: Sequence[MetricDef]) -> tuple[Path, ...]:
    """``out_dir/figures/<metric>.pdf`` and ``.svg`` for each of ``metrics`` that has values."""
    folder = out_dir / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for d in metrics:
        data = _values(grouped, d)
        if not data:
            continue
        fig = _draw(d, data)
        for fmt in FORMATS:
            written.append(write_atomic(folder / f"{d.name}.{fmt}", _saver(fig, fmt)))
    return tuple(written)
