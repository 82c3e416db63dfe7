"""The figures section of a trial page: interactive panels, their print twins, what is left out.

Each panel is a ``<section class="panel">`` with its title, the Bokeh root (``screen-only``), the
static SVG (``print-only``, a ``data:`` image) and its caption; panels are grouped under ``<h3>``
headings. The panels left out are listed with one line each.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Sequence
from dataclasses import dataclass

from ductam_logs.model.trial import Trial
from ductam_logs.reports.escape import esc
from ductam_logs.reports.panels.bokeh_view import embed_panels
from ductam_logs.reports.panels.clocks import OwnClock
from ductam_logs.reports.panels.model import PanelSet
from ductam_logs.reports.panels.paper import trial_panels
from ductam_logs.reports.panels.svg_view import panel_svg

__all__ = ["FiguresSection", "figures_section", "panels_section"]


@dataclass(frozen=True)
class FiguresSection:
    """HTML of the section, the JSON data block and the scripts the page must run."""

    html: str
    data_block: str
    scripts: tuple[str, ...]
    panel_keys: tuple[str, ...]


def _omitted(panels: PanelSet) -> str:
    if not panels.omitted:
        return ""
    items = "".join(f"<li><b>{esc(o.title)}</b>: {esc(o.reason)}</li>" for o in panels.omitted)
    return f'<div class="box omitted" id="panels-omitted"><b>Not drawn:</b><ul>{items}</ul></div>'


def figures_section(trial: Trial, contacts: Sequence[tuple[float, float]] = (),
                    print_svg: bool = True, panels: PanelSet | None = None,
                    clocks: Sequence[OwnClock] = ()) -> FiguresSection:
    """The interactive figures of ``trial``: ``panels`` when given (built once by the
    pipeline for the page and the ``.rrd``), else :func:`~.paper.trial_panels` (``clocks``:
    the sources left on their own clock)."""
    a, b = trial.time_span()
    return panels_section(panels if panels is not None
                          else trial_panels(trial, contacts, clocks),
                          (a, b) if math.isfinite(a) and b > a else None, print_svg)


def panels_section(panels: PanelSet, t_range: tuple[float, float] | None,
                   print_svg: bool = True) -> FiguresSection:
    """The section of any :class:`PanelSet` (time panels linked over ``t_range``, s)."""
    if not panels.panels:
        return FiguresSection('<p class="na">No stream to plot: nothing in this trial could '
                              'be drawn (the Data quality section below says what was read).</p>'
                              + _omitted(panels), "",
                              (), ())
    embed = embed_panels(panels.panels, t_range)
    parts = []
    group = None
    for panel in panels.panels:
        if panel.group != group:
            group = panel.group
            parts.append(f"<h3>{esc(group)}</h3>")
        static = ""
        if print_svg:
            uri = base64.b64encode(panel_svg(panel)).decode("ascii")
            static = (f'<img class="print-only" alt="{esc(panel.title)}" '
                      f'src="data:image/svg+xml;base64,{uri}">')
        parts.append(f'<section class="panel" id="panel-{esc(panel.key)}" '
                     f'data-kind="{esc(panel.kind.value)}"><h4>{esc(panel.title)}</h4>'
                     f'<div class="screen-only">{embed.divs[panel.key]}</div>{static}'
                     f'<p class="caption">{esc(panel.caption)}</p></section>')
    hint = ('<p class="sub screen-only">Drag to pan, wheel to zoom (the time axes move '
            "together), hover for values, click a legend entry to hide its series.</p>")
    return FiguresSection(hint + "".join(parts) + _omitted(panels), embed.data_block,
                          embed.scripts, tuple(p.key for p in panels.panels))
