"""Paper-style figures of a campaign: one per key metric, the trials' values by group.

Each figure is a horizontal box plot per group (median, quartiles, whiskers at 1.5 IQR) with
every trial's value drawn over it as a jittered point (deterministic jitter; duct groups blue,
the others orange), in the catalog unit with the catalog label; written as
``figures/<metric>.pdf`` and ``.svg`` (vector; text as text in the SVG, matplotlib's Type 3
fonts in the PDF). Groups without a value are left out; a metric no group has is not drawn.
matplotlib is used through :class:`matplotlib.figure.Figure` (no pyplot, no global state).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ductam_logs.atomic import write_atomic
from ductam_logs.metrics.catalog import MetricDef
from ductam_logs.reports.escape import mpl_text

if TYPE_CHECKING:
    from ductam_logs.reports.campaign_stats import GroupedTable

__all__ = ["FORMATS", "write_metric_figures"]

#: File formats of every figure.
FORMATS = ("pdf", "svg")


def _values(grouped: GroupedTable, d: MetricDef) -> list[tuple[str, np.ndarray]]:
    from ductam_logs.reports.campaign_stats import numeric_metrics

    names = [m.name for m in numeric_metrics()]
    if d.name not in names:  # a text column of the index (task outcome, duct sign): no figure
        return []
    j = names.index(d.name)
    out = []
    for name in grouped.groups:
        v = grouped.values[grouped.rows(name), j]
        v = v[np.isfinite(v)]
        if v.size:
            out.append((name, v))
    return out


def _draw(d: MetricDef, data: Sequence[tuple[str, np.ndarray]]) -> Any:
    """Horizontal box plots, one row per group (top to bottom in name order), the trials as
    points over them; margins sized from the longest group name (no tight-bbox second pass)."""
    from matplotlib.figure import Figure

    labels = [mpl_text(n, 40) for n, _ in data]
    left_in = 0.25 + 0.075 * max(len(x) for x in labels)
    width_in, height_in = left_in + 3.6, 0.9 + 0.32 * len(data)
    fig = Figure(figsize=(width_in, height_in), dpi=100)
    fig.subplots_adjust(left=left_in / width_in, right=1 - 0.15 / width_in,
                        top=1 - 0.15 / height_in, bottom=0.55 / height_in)
    ax = fig.add_subplot(1, 1, 1)
    pos = np.arange(len(data), 0, -1)
    ax.boxplot([v for _, v in data], positions=pos, widths=0.55, showfliers=False,
               orientation="horizontal", medianprops={"color": "black"})
    rng = np.random.default_rng(0)
    xs = np.concatenate([v for _, v in data])
    ys = np.concatenate([p + rng.uniform(-0.15, 0.15, v.size) for p, (_, v) in zip(pos, data,
                                                                                     strict=True)])
    colors = np.concatenate([np.full(v.size, "tab:blue" if "duct" in n else "tab:orange")
                             for n, v in data])
    ax.scatter(xs, ys, s=10, c=colors, alpha=0.75, linewidths=0, zorder=3)
    ax.set_yticks(pos, labels)
    ax.set_xlabel(mpl_text(f"{d.label} ({d.unit})" if d.unit else d.label))
    ax.grid(axis="x", alpha=0.3)
    return fig


def _saver(fig: Any, fmt: str) -> Callable[[Path], None]:
    """A writer of ``fig`` as ``fmt`` (no creation date: the same figure gives the same file)."""
    meta = {"CreationDate": None} if fmt == "pdf" else {"Date": None}

    def save(tmp: Path) -> None:
        import matplotlib

        # SVG text as text (editable, and cheaper to write than glyph paths); the PDF keeps
        # matplotlib's Type 3 fonts (embedding TrueType, pdf.fonttype 42, took 3x as long)
        with matplotlib.rc_context({"svg.fonttype": "none"}):
            fig.savefig(tmp, format=fmt, metadata=meta)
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
