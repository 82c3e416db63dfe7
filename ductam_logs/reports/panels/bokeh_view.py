"""Panels drawn with Bokeh, embedded in the report page without any fetch.

All panels of a page are roots of one Bokeh document, so the time panels share one x range (zoom
or pan one and the others follow). Each plot has pan, box and wheel zoom, reset, a hover tool
that shows the series, time and value, and a legend *outside* the data area (right of it) whose
entries hide their series when clicked. The document's JSON goes into a
``<script type="application/json">`` data block (never executed, ``<``, ``>`` and ``&`` escaped);
the executed scripts are BokehJS itself (inlined, :data:`bokeh.resources.INLINE`) and Bokeh's
small loader that reads that block, each allowed by its SHA-256 in the page's CSP.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ductam_logs.reports.panels.model import Panel, PanelKind

__all__ = ["BokehEmbed", "embed_panels"]

DOCS_ID = "bokeh-docs"
#: Width of the y-axis side and of the legend column (px), the same for every panel.
LEFT_PX, LEGEND_PX = 72, 250
#: Legend labels are cut to this many characters so the legend column keeps its width.
LABEL_CHARS = 32
_TOOLS = "pan,box_zoom,wheel_zoom,reset"


@dataclass(frozen=True)
class BokehEmbed:
    """What the page needs: one root ``<div>`` per panel (by panel key), the JSON data block and
    the scripts to run (BokehJS first, then the loader)."""

    divs: dict[str, str]
    data_block: str
    scripts: tuple[str, ...]


def _figure(panel: Panel, x_range: Any) -> Any:
    from bokeh.models import HoverTool
    from bokeh.models.annotations import Legend
    from bokeh.plotting import figure

    kwargs: dict[str, Any] = {"height": panel.height, "sizing_mode": "stretch_width",
                              "tools": _TOOLS, "active_scroll": "wheel_zoom",
                              "x_axis_label": panel.x_label, "y_axis_label": panel.y_label,
                              "toolbar_location": "above", "output_backend": "canvas"}
    if panel.kind in (PanelKind.TIME, PanelKind.SPECTROGRAM) and x_range is not None:
        kwargs["x_range"] = x_range
    if panel.log_y:
        kwargs["y_axis_type"] = "log"
    if panel.kind is PanelKind.XY:
        kwargs["match_aspect"] = True
    fig = figure(**kwargs)
    # fixed side widths so the data areas of all panels line up (one time axis, read down)
    fig.min_border_left = LEFT_PX
    fig.min_border_right = LEGEND_PX
    legend = Legend(items=[], click_policy="hide", location="top_left",
                    label_text_font_size="11px", spacing=0, margin=4)
    fig.add_layout(legend, "right")
    hover = HoverTool(tooltips=[("series", "$name"), (panel.x_label, "$snap_x{0.000}"),
                                (panel.y_label, "$snap_y{0.0000}")], line_policy="nearest")
    fig.add_tools(hover)
    return fig


def _draw(fig: Any, panel: Panel) -> None:
    """Glyphs added directly (``add_glyph``: one model per glyph, not the five of
    ``figure.line``), one legend item per band label and per line."""
    from bokeh.models import ColumnDataSource, LinearColorMapper
    from bokeh.models.annotations import ColorBar, LegendItem
    from bokeh.models.glyphs import Line as BkLine
    from bokeh.models.glyphs import Scatter, VStrip
    from bokeh.palettes import Viridis256

    items = []
    for band_label in dict.fromkeys(b.label for b in panel.bands):
        group = [b for b in panel.bands if b.label == band_label]
        src = ColumnDataSource({"x0": [b.start_s for b in group],
                                "x1": [b.end_s for b in group]})
        glyph = VStrip(x0="x0", x1="x1", fill_color=group[0].colour,
                       fill_alpha=group[0].alpha, line_alpha=0)
        r = fig.add_glyph(src, glyph, name=band_label)
        items.append(LegendItem(label=_short(band_label), renderers=[r]))
    sources: dict[int, Any] = {}                 # one data source per table, shared by its lines
    for line in panel.lines:
        if line.table not in sources:
            table = panel.tables[line.table]
            data: dict[str, Any] = {"x": np.asarray(table.x, np.float32)}
            data.update({f"c{i}": np.asarray(table.columns[:, i], np.float32)
                         for i in range(len(table.names))})
            sources[line.table] = ColumnDataSource(data)
        src = sources[line.table]
        y = f"c{panel.tables[line.table].names.index(line.column)}"
        if line.dash == "dots":
            r = fig.add_glyph(src, Scatter(x="x", y=y, size=6, fill_color=line.colour,
                                           line_color=line.colour), name=line.label)
        else:
            r = fig.add_glyph(src, BkLine(x="x", y=y, line_color=line.colour,
                                          line_width=line.width, line_dash=line.dash),
                              name=line.label)
        items.append(LegendItem(label=_short(line.label), renderers=[r]))
    fig.legend[0].items = items
    if panel.image is not None:
        img = panel.image
        finite = img.values[np.isfinite(img.values)]
        low, high = (np.percentile(finite, [5, 99.5]) if finite.size else (0.0, 1.0))
        mapper = LinearColorMapper(palette=Viridis256, low=float(low), high=float(high))
        fig.image(image=[img.values.astype(np.float32)], x=img.x0, y=img.y0,
                  dw=img.x1 - img.x0, dh=img.y1 - img.y0, color_mapper=mapper,
                  name="spectrogram")
        fig.add_layout(ColorBar(color_mapper=mapper, title=img.label, width=10), "right")
        fig.y_range.range_padding = 0
        fig.legend[0].visible = False


def embed_panels(panels: Sequence[Panel], t_range: tuple[float, float] | None) -> BokehEmbed:
    """Bokeh plots of ``panels`` in one document (time panels linked over ``t_range``)."""
    from bokeh.document import Document
    from bokeh.embed.bundle import bundle_for_objs_and_resources
    from bokeh.embed.elements import script_for_render_items
    from bokeh.embed.util import standalone_docs_json_and_render_items
    from bokeh.models import Range1d
    from bokeh.resources import Resources

    x_range = Range1d(start=t_range[0], end=t_range[1]) if t_range is not None else None
    figs = []
    for panel in panels:
        fig = _figure(panel, x_range)
        _draw(fig, panel)
        figs.append(fig)
    doc = Document()
    with doc.models.freeze():                 # one model walk, not one per root
        for fig in figs:
            doc.add_root(fig)
    docs_json, [item] = standalone_docs_json_and_render_items(figs)
    data = json.dumps(docs_json, separators=(",", ":"), allow_nan=False, default=_plain)
    data = data.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    from bokeh.core.types import ID

    loader = script_for_render_items(ID(DOCS_ID), [item])
    # inline BokehJS, logging only warnings and errors (no info lines on the console)
    bundle = bundle_for_objs_and_resources(figs, Resources(mode="inline", log_level="warn"))
    library = tuple(bundle.js_raw)
    divs = {}
    for panel, root in zip(panels, item.roots, strict=True):
        divs[panel.key] = f'<div class="bk-plot" id="{root.elementid}"></div>'
    block = f'<script type="application/json" id="{DOCS_ID}">{data}</script>'
    return BokehEmbed(divs, block, (*library, loader))


def _short(label: str) -> str:
    return label if len(label) <= LABEL_CHARS else label[: LABEL_CHARS - 1] + "…"


def _plain(value: Any) -> Any:
    """JSON for what :func:`json.dumps` does not know (numpy scalars)."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot serialize {type(value).__name__}")
