"""Panels that draw a source whose clock could not be aligned onto the flight log's say so.

The metrics align every source's clock onto the flight log
(:func:`~ductam_logs.metrics.alignment.align_trial`). A source it could not align (a trial
shorter than the overlap the correlation needs, a flat signal, an ambiguous peak) keeps its own
clock: its samples are still drawn, but their times may be offset from the flight log's, from
the other sources' and from the shaded intervals (contacts, modes), which are on the flight
log's clock. :func:`note_own_clocks` adds one sentence saying so to the caption of each panel
that draws such a source's sample times (:attr:`~.model.Panel.sources`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

from ductam_logs.metrics.alignment import AlignmentReport
from ductam_logs.reports.panels.model import Panel, PanelKind, PanelSet

__all__ = ["OwnClock", "note_own_clocks", "own_clocks"]

#: Panels with a time axis or samples paired by time (an x-y path is drawn without its times).
_TIMED = frozenset({PanelKind.TIME, PanelKind.SCATTER})


@dataclass(frozen=True)
class OwnClock:
    """A source left on its own clock, and why its offset to the flight log is not known."""

    source: str
    reason: str


def _sentence(clocks: Sequence[OwnClock]) -> str:
    """One sentence for the sources of one panel (their reasons once each)."""
    names = " and ".join(c.source for c in clocks)
    reasons = list(dict.fromkeys(c.reason for c in clocks))
    why = reasons[0] if len(reasons) == 1 else "; ".join(f"{c.source}: {c.reason}"
                                                          for c in clocks)
    if len(clocks) == 1:
        return (f"{names} is drawn on its own clock: it could not be aligned onto the flight "
                f"log's ({why}), so its times may be offset from the flight log's and from the "
                "shaded intervals.")
    return (f"{names} are drawn on their own clocks: they could not be aligned onto the flight "
            f"log's ({why}), so their times may be offset from the flight log's and from the "
            "shaded intervals.")


def own_clocks(alignment: AlignmentReport | None) -> tuple[OwnClock, ...]:
    """The sources the alignment left on their own clock (none when there was no flight log
    to align onto, the alignment was switched off or did not run: then no clock is compared)."""
    if alignment is None or alignment.reference_source is None:
        return ()
    return tuple(OwnClock(s.source, s.reason or "no reason recorded")
                 for s in alignment.sources if not s.applied)


def note_own_clocks(panels: PanelSet, clocks: Sequence[OwnClock]) -> PanelSet:
    """``panels`` with the caption of every timed panel that draws a source of ``clocks``
    extended by that source's sentence (once per source)."""
    if not clocks:
        return panels
    by_source = {c.source: c for c in clocks}
    out: list[Panel] = []
    for panel in panels.panels:
        hit = [by_source[s] for s in dict.fromkeys(panel.sources) if s in by_source]
        if hit and panel.kind in _TIMED:
            panel = dataclasses.replace(panel, caption=f"{panel.caption} {_sentence(hit)}")
        out.append(panel)
    return dataclasses.replace(panels, panels=tuple(out))
