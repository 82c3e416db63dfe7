"""Paper-style figures of a campaign: one per key metric, the trials' values by group.

Each figure is a horizontal box plot per group (median, quartiles, whiskers to the furthest
value within 1.5 IQR of the box, as matplotlib's ``boxplot`` draws them) with every trial's
value drawn over it as a jittered point (deterministic jitter; duct groups blue, the others
orange), in the catalog unit with the catalog label; written as ``figures/<metric>.pdf`` and
``.svg``. Groups without a value are left out; a metric no group has is not drawn.

Publication style (:func:`publication_style`, scoped to the drawing and saving: nothing is set
at import or left set after): vector files, the PDF's fonts embedded as TrueType (Type 42; no
Type 3, which journals reject), SVG text as text; Liberation Serif (Times metrics) when the
system has it, DejaVu Serif otherwise; ASCII hyphen-minus on the axes (the Unicode minus is
outside the font's first 256 glyphs and would embed the font twice). The boxes, whiskers,
caps and medians are two line collections and the points one marker line per colour (one
``<use>`` per trial in the SVG, ``<g id="trials-duct">`` and ``"trials-other"``), so a figure
costs a few artists whatever the number of groups; the value axis has fixed ticks
(:func:`fixed_ticks`). matplotlib is used through :class:`matplotlib.figure.Figure` (no pyplot,
no global state).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import io
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from ductam_logs import __version__
from ductam_logs.atomic import write_bytes_atomic, write_text_atomic
from ductam_logs.metrics.catalog import MetricDef
from ductam_logs.reports.escape import mpl_text

__all__ = ["DRAWING_MODULES", "FORMATS", "FigureJob", "MetricGroups", "box_stats",
           "content_digest", "fixed_ticks", "metric_figure_jobs", "publication_style", "render",
           "write_job", "write_metric_figures"]

FloatArray = npt.NDArray[np.float64]

#: File formats of every figure.
FORMATS = ("pdf", "svg")
#: Preferred serif font (metric-compatible with Times) and the fallback matplotlib ships.
FONTS = ("Liberation Serif", "DejaVu Serif")
DUCT_COLOUR, OTHER_COLOUR = "#1f77b4", "#ff7f0e"
#: The modules whose source is part of every figure's digest (this package's ``reports/``).
DRAWING_MODULES = ("campaign_figures.py", "campaign_overlays.py", "escape.py")


class MetricGroups(Protocol):
    """The trials' metric values by group (:class:`~.campaign_stats.GroupedTable` is one)."""

    @property
    def groups(self) -> tuple[str, ...]: ...

    def metric_values(self, name: str, metric: MetricDef) -> npt.NDArray[np.float64]: ...


def _font() -> str:
    """The first of :data:`FONTS` this system has (matplotlib caches the lookup)."""
    from matplotlib import font_manager

    for name in FONTS[:-1]:
        try:
            font_manager.findfont(font_manager.FontProperties(family=name),
                                  fallback_to_default=False)
        except ValueError:
            continue
        return name
    return FONTS[-1]


@contextlib.contextmanager
def publication_style() -> Iterator[None]:
    """matplotlib settings of the campaign figures, for the ``with`` block only."""
    import matplotlib

    with matplotlib.rc_context({
            "pdf.fonttype": 42, "ps.fonttype": 42, "pdf.compression": 1, "svg.fonttype": "none",
            "svg.hashsalt": "ductam", "font.family": _font(), "font.size": 8.0,
            "axes.unicode_minus": False, "axes.linewidth": 0.6, "lines.linewidth": 0.9,
            "xtick.major.width": 0.6, "ytick.major.width": 0.6, "legend.fontsize": 7.0,
            "legend.frameon": False}):
        yield


def _drawing_code() -> bytes:
    """SHA-256 of the modules that draw the campaign figures and of matplotlib's version: a
    change to how a figure is drawn changes every digest (no version to bump by hand)."""
    import matplotlib

    h = hashlib.sha256(f"{__version__}\0{matplotlib.__version__}".encode())
    here = Path(__file__).parent
    for name in DRAWING_MODULES:
        try:
            h.update((here / name).read_bytes())
        except OSError:
            h.update(f"{name}: unreadable".encode())
    return h.digest()


def content_digest(*parts: object) -> str:
    """SHA-256 of what a figure is drawn from (arrays by their bytes, anything else by
    ``repr``) and of the drawing code (:func:`_drawing_code`)."""
    h = hashlib.sha256(_drawing_code())
    for p in parts:
        if isinstance(p, np.ndarray):
            h.update(np.ascontiguousarray(p).tobytes())
        else:
            h.update(repr(p).encode())
        h.update(b"\0")
    return h.hexdigest()


@dataclass(frozen=True, eq=False)
class FigureJob:
    """One figure to write as ``folder/<stem>.pdf`` and ``.svg``.

    Attributes:
        draw: makes the :class:`~matplotlib.figure.Figure` (a module-level function with its
            arguments, e.g. a :func:`functools.partial`: picklable, so a worker can run it).
        folder / stem: where the files go.
        digest: :func:`content_digest` of the figure's inputs; the figure is not drawn again
            when both files exist and were written from the same digest (``.<stem>.sha256``
            beside them), so a campaign re-run with unchanged trials redraws nothing.
    """

    draw: Callable[[], Any]
    folder: Path
    stem: str
    digest: str

    @property
    def files(self) -> tuple[Path, ...]:
        return tuple(self.folder / f"{self.stem}.{fmt}" for fmt in FORMATS)

    @property
    def stamp(self) -> Path:
        return self.folder / f".{self.stem}.sha256"

    def current(self) -> bool:
        """Both files exist and were written from this digest."""
        if not all(f.is_file() for f in self.files):
            return False
        try:
            return self.stamp.read_text(encoding="ascii").strip() == self.digest
        except (OSError, UnicodeDecodeError):
            return False


def write_job(job: FigureJob) -> tuple[Path, ...]:
    """Draw ``job``'s figure and write its files (no creation date: the same figure gives the
    same bytes), in :func:`publication_style`; then its digest stamp."""
    with publication_style():
        fig = job.draw()
        for fmt, path in zip(FORMATS, job.files, strict=True):
            buf = io.BytesIO()
            fig.savefig(buf, format=fmt,
                        metadata={"CreationDate": None} if fmt == "pdf" else {"Date": None})
            write_bytes_atomic(path, buf.getvalue())
    write_text_atomic(job.stamp, job.digest + "\n")
    return job.files


def render(jobs: Sequence[FigureJob], workers: int = 1) -> tuple[Path, ...]:
    """Write every job not :meth:`~FigureJob.current`; returns all the jobs' files.

    With ``workers`` > 1 the figures are drawn in that many forked processes (when this
    process may fork: POSIX and a single thread; otherwise, and if a worker dies, here).
    """
    import multiprocessing as mp
    import threading

    todo = [j for j in jobs if not j.current()]
    if (workers > 1 and len(todo) > 1 and "fork" in mp.get_all_start_methods()
            and threading.active_count() == 1):
        from concurrent.futures import ProcessPoolExecutor
        from concurrent.futures.process import BrokenProcessPool

        try:
            with ProcessPoolExecutor(min(workers, len(todo)),
                                     mp_context=mp.get_context("fork")) as pool:
                list(pool.map(write_job, todo))
        except BrokenProcessPool:
            pass                # the rest below, in this process
        todo = [j for j in todo if not j.current()]
    for job in todo:
        write_job(job)
    return tuple(f for j in jobs for f in j.files)


def fixed_ticks(axis: Any, limits: tuple[float, float], nbins: int = 4) -> None:
    """Give ``axis`` (a matplotlib ``XAxis``/``YAxis``, and every axis shared with it) fixed
    ticks and labels: the values matplotlib's default locator would choose with ``nbins`` bins
    (steps 1, 2, 2.5, 5, 10), those within ``limits`` only, each labelled with the fewest
    decimals that state every one of them exactly; a draw then runs no locator or formatter
    and makes no tick outside the view."""
    from matplotlib.ticker import MaxNLocator

    lo, hi = (float(x) for x in sorted(limits))
    found: FloatArray = np.asarray(
        MaxNLocator(nbins=nbins, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi), dtype=np.float64)
    span = max(hi - lo, 1e-12)
    values = found[(found >= lo - 1e-9 * span) & (found <= hi + 1e-9 * span)]
    tol = 1e-9 * max(float(np.max(np.abs(values))) if values.size else 1.0, 1e-300)
    decimals = next((d for d in range(10)
                     if np.allclose(np.round(values, d), values, rtol=0, atol=tol)), 10)
    values = np.where(np.abs(values) < tol * 1e-3, 0.0, values)     # no "-0"
    axis.set_ticks(values, [f"{v:.{decimals}f}" for v in values])


def box_stats(values: FloatArray) -> tuple[float, float, float, float, float]:
    """(low whisker, first quartile, median, third quartile, high whisker) of finite values:
    linear-interpolated percentiles; whiskers at the furthest values within 1.5 IQR of the box
    (matplotlib's ``boxplot`` rule)."""
    q1, med, q3 = (float(x) for x in np.percentile(values, [25, 50, 75]))
    iqr = q3 - q1
    inside_lo = values[values >= q1 - 1.5 * iqr]
    inside_hi = values[values <= q3 + 1.5 * iqr]
    lo = float(inside_lo.min()) if inside_lo.size else q1
    hi = float(inside_hi.max()) if inside_hi.size else q3
    return min(lo, q1), q1, med, q3, max(hi, q3)


def _values(grouped: MetricGroups, d: MetricDef) -> list[tuple[str, FloatArray]]:
    out = []
    for name in grouped.groups:
        v = grouped.metric_values(name, d)
        v = v[np.isfinite(v)]
        if v.size:
            out.append((name, v))
    return out


def _draw(axis_label: str, data: Sequence[tuple[str, FloatArray]]) -> Any:
    """Horizontal box plots, one row per group (top to bottom in name order), the trials as
    points over them; margins sized from the longest group name (no tight-bbox second pass)."""
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    labels = [mpl_text(n, 40) for n, _ in data]
    left_in = 0.25 + 0.07 * max(len(x) for x in labels)
    width_in, height_in = left_in + 3.6, 0.9 + 0.32 * len(data)
    fig = Figure(figsize=(width_in, height_in), dpi=100)
    fig.subplots_adjust(left=left_in / width_in, right=1 - 0.15 / width_in,
                        top=1 - 0.15 / height_in, bottom=0.55 / height_in)
    ax = fig.add_subplot(1, 1, 1)
    pos = np.arange(len(data), 0, -1, dtype=np.float64)
    half, cap = 0.275, 0.1375
    frames, medians = [], []
    for p, (_, v) in zip(pos, data, strict=True):
        lo, q1, med, q3, hi = box_stats(v)
        frames += [[(q1, p - half), (q3, p - half), (q3, p + half), (q1, p + half),
                    (q1, p - half)],
                   [(lo, p), (q1, p)], [(q3, p), (hi, p)],
                   [(lo, p - cap), (lo, p + cap)], [(hi, p - cap), (hi, p + cap)]]
        medians.append([(med, p - half), (med, p + half)])
    ax.add_collection(LineCollection(frames, colors="#333333", linewidths=0.8, gid="boxes"))
    ax.add_collection(LineCollection(medians, colors="black", linewidths=1.4, gid="medians"))
    rng = np.random.default_rng(0)
    xs = np.concatenate([v for _, v in data])
    ys = np.concatenate([p + rng.uniform(-0.15, 0.15, v.size)
                         for p, (_, v) in zip(pos, data, strict=True)])
    duct = np.concatenate([np.full(v.size, "duct" in n) for n, v in data])
    for which, colour, gid in ((duct, DUCT_COLOUR, "trials-duct"),
                               (~duct, OTHER_COLOUR, "trials-other")):
        if which.any():     # one marker line per colour: one <use> per trial in the SVG
            ax.plot(xs[which], ys[which], ls="none", marker="o", ms=3.2, mew=0,
                    color=colour, alpha=0.75, zorder=3, gid=gid)
    lo, hi = float(xs.min()), float(xs.max())
    pad = 0.05 * (hi - lo) if hi > lo else max(abs(lo) * 0.05, 0.5)
    ax.set_xlim(lo - pad, hi + pad)
    fixed_ticks(ax.xaxis, (lo - pad, hi + pad), nbins=6)
    ax.set_ylim(0.4, len(data) + 0.6)
    ax.set_yticks(pos, labels)
    ax.set_xlabel(mpl_text(axis_label))
    ax.grid(axis="x", alpha=0.3, linewidth=0.3)
    return fig


def metric_figure_jobs(out_dir: Path, grouped: MetricGroups,
                       metrics: Sequence[MetricDef]) -> tuple[FigureJob, ...]:
    """The figures ``out_dir/figures/<metric>.pdf`` / ``.svg`` of each of ``metrics`` (each
    one of :func:`~.campaign_stats.numeric_metrics`) that has values."""
    folder = out_dir / "figures"
    jobs = []
    for d in metrics:
        data = _values(grouped, d)
        if data:
            digest = content_digest(d.name, d.label, d.unit, *(x for n, v in data
                                                               for x in (n, v)))
            label = f"{d.label} ({d.unit})" if d.unit else d.label   # (a MetricDef holds
            # getter closures: not picklable for a worker process)
            jobs.append(FigureJob(functools.partial(_draw, label, data), folder, d.name, digest))
    return tuple(jobs)


def write_metric_figures(out_dir: Path, grouped: MetricGroups, metrics: Sequence[MetricDef],
                         workers: int = 1) -> tuple[Path, ...]:
    """Write :func:`metric_figure_jobs` (:func:`render`); returns the files."""
    return render(metric_figure_jobs(out_dir, grouped, metrics), workers)
