"""What a panel shows, independent of the drawing library.

A :class:`Panel` is one plot: a title, axis labels with units, line series on a shared sample
table (:class:`SeriesTable`: one time column and several value columns, already decimated),
background bands (armed, flight mode, contacts) and, for spectra, an image. Times are on the trial
clock (s); the units are in the axis labels.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
import numpy.typing as npt

__all__ = ["Band", "Image", "Level", "Line", "Omitted", "Panel", "PanelKind", "PanelSet",
           "SeriesTable"]

FloatArray = npt.NDArray[np.float64]


class PanelKind(StrEnum):
    """How the x axis of a panel reads: trial time (linked across panels), x-y, frequency."""

    TIME = "time"
    XY = "xy"
    SPECTRUM = "spectrum"
    SPECTROGRAM = "spectrogram"
    SCATTER = "scatter"          #: one quantity against another (own scales, not linked)


@dataclass(frozen=True, eq=False)
class SeriesTable:
    """Samples shared by several lines: ``x`` (N,) and ``columns`` (N, k) float arrays.

    ``names`` label the columns; NaN rows are gaps (drawn as breaks in the line).
    """

    x: FloatArray
    columns: FloatArray
    names: tuple[str, ...]

    def column(self, name: str) -> FloatArray:
        return np.asarray(self.columns[:, self.names.index(name)])


@dataclass(frozen=True)
class Line:
    """One series: a column of a table, its legend label, colour and dash ("solid", "dashed",
    "dotted"; "dots": markers only). ``hidden``: drawn hidden (its legend entry shows it) and
    left out of the print rendering."""

    table: int
    column: str
    label: str
    colour: str
    dash: str = "solid"
    width: float = 1.4
    hidden: bool = False


@dataclass(frozen=True)
class Band:
    """A background interval on the time axis (s): armed, a flight mode, a contact."""

    start_s: float
    end_s: float
    label: str
    colour: str
    alpha: float = 0.15


@dataclass(frozen=True)
class Level:
    """A horizontal background band from ``low`` to ``high`` in y-axis units (a threshold
    zone, e.g. Flight Review's green / orange / red vibration levels)."""

    low: float
    high: float
    label: str
    colour: str
    alpha: float = 0.18


@dataclass(frozen=True, eq=False)
class Image:
    """A spectrogram: ``values`` (rows = y bins, columns = x bins), its extent and colour label."""

    values: FloatArray
    x0: float
    x1: float
    y0: float
    y1: float
    label: str


@dataclass(frozen=True, eq=False)
class Panel:
    """One plot.

    Attributes:
        key: short unique id (an HTML id: ``[a-z0-9-]``).
        title / caption: shown above / below; the caption says where the data came from.
        kind: time (the x range is linked), x-y (equal scales), spectrum or spectrogram.
        x_label / y_label: axis labels with units.
        tables / lines: the data and the series drawn from it.
        bands: background intervals (time panels).
        levels: horizontal background bands (threshold zones, y-axis units).
        image: a spectrogram's image.
        log_y: logarithmic y axis (spectra).
        height: the plot's height in CSS pixels.
        sources: ids of the sources whose sample times the panel draws (a time panel's x axis,
            or a pairing of samples by time), for :func:`~.clocks.note_own_clocks`.
    """

    key: str
    title: str
    caption: str
    kind: PanelKind
    x_label: str
    y_label: str
    tables: tuple[SeriesTable, ...] = ()
    lines: tuple[Line, ...] = ()
    bands: tuple[Band, ...] = ()
    image: Image | None = None
    log_y: bool = False
    height: int = 240
    group: str = ""
    levels: tuple[Level, ...] = ()
    sources: tuple[str, ...] = ()


@dataclass(frozen=True)
class Omitted:
    """A panel that is not drawn, with one line saying what is missing."""

    title: str
    reason: str
    group: str = ""


@dataclass(frozen=True, eq=False)
class PanelSet:
    """The panels of one trial in page order, and those left out."""

    panels: tuple[Panel, ...] = ()
    omitted: tuple[Omitted, ...] = field(default_factory=tuple)
