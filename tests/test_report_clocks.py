"""Captions of panels drawing a source left on its own clock (reports/panels/clocks.py)."""

from __future__ import annotations

import numpy as np

from ductam_logs.metrics.alignment import AlignmentReport, SourceAlignment
from ductam_logs.reports.panels.clocks import OwnClock, note_own_clocks, own_clocks
from ductam_logs.reports.panels.model import Panel, PanelKind, PanelSet, SeriesTable


def _aligned(source: str, applied: bool, reason: str | None = None) -> SourceAlignment:
    return SourceAlignment(source, "mocap", 0.1 if applied else None, None, None, (), applied,
                           reason)


def _panel(key: str, kind: PanelKind, sources: tuple[str, ...]) -> Panel:
    table = SeriesTable(np.arange(3.0), np.zeros((3, 1)), ("v",))
    return Panel(key, key, f"caption {key}.", kind, "t", "v", (table,), sources=sources)


def test_own_clocks_are_the_sources_not_applied() -> None:
    rep = AlignmentReport("fcu", (_aligned("mocap", False, "too short"), _aligned("rig", True),
                                  _aligned("onboard", False)))
    assert own_clocks(rep) == (OwnClock("mocap", "too short"),
                               OwnClock("onboard", "no reason recorded"))
    # nothing to align onto, alignment off or no metrics: no clock is compared
    assert own_clocks(AlignmentReport(None, (_aligned("mocap", False, "x"),))) == ()
    assert own_clocks(AlignmentReport(None, (), "alignment switched off")) == ()
    assert own_clocks(None) == ()


def test_only_timed_panels_drawing_the_source_are_noted_once_per_source() -> None:
    panels = PanelSet((_panel("a", PanelKind.TIME, ("mocap", "fcu", "mocap")),
                       _panel("b", PanelKind.TIME, ("fcu",)),
                       _panel("c", PanelKind.XY, ("mocap",)),
                       _panel("d", PanelKind.SCATTER, ("mocap", "rig")),
                       _panel("e", PanelKind.TIME, ())))
    clocks = (OwnClock("mocap", "too short"), OwnClock("rig", "flat signal"))
    out = {p.key: p.caption for p in note_own_clocks(panels, clocks).panels}
    assert out["a"] == ("caption a. mocap is drawn on its own clock: it could not be aligned "
                        "onto the flight log's (too short), so its times may be offset from the "
                        "flight log's and from the shaded intervals.")
    assert out["b"] == "caption b." and out["c"] == "caption c." and out["e"] == "caption e."
    assert out["d"].startswith("caption d. mocap and rig are drawn on their own clocks: they "
                               "could not be aligned onto the flight log's (mocap: too short; "
                               "rig: flat signal)")
    assert note_own_clocks(panels, ()) is panels
