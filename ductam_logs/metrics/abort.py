"""Where a trial's flight ends early: an abort or kill the log itself records.

After a kill switch or a flight termination the vehicle falls; the samples that follow are not
flight, and a metric that reads them (the largest |pitch| of a failed push) would report the
fall. The abort is taken from the trial's own ``events`` streams, never from ground truth:

* a logged message of level ``error`` (or PX4's emergency..critical, which the parser maps to
  ``error``) whose text names an abort, a kill (switch) or a flight termination;
* a ``nav_state`` change to ``TERMINATION`` (kind ``info``).

The flight log's events are searched first (its clock is the trial's reference), then the other
sources' in source order; the earliest matching event of the first stream that has one wins.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Final

from ductam_logs.metrics.base import SourceRole, source_role
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Trial

__all__ = ["AbortEvent", "find_abort"]

_ABORT_TEXT: Final = re.compile(
    r"\b(abort(ed)?|kill(ed)?([ -]?switch)?|flight termination|terminat(ed|ion))\b", re.I)


@dataclass(frozen=True)
class AbortEvent:
    """An abort found in a trial's events.

    Attributes:
        t_s: time of the event on the trial clock, s.
        text: the event's text (data from the file).
        source: the source whose events recorded it.
    """

    t_s: float
    text: str
    source: str


def find_abort(trial: Trial) -> AbortEvent | None:
    """The trial's first abort / kill / termination event (see the module doc), or None."""
    streams = sorted(trial.find(StreamKind.EVENTS),
                     key=lambda s: source_role(trial, s.source) != SourceRole.FLIGHT_LOG.value)
    for s in streams:
        df = s.data
        if not len(df):
            continue
        kind = df["kind"].astype(str).to_numpy()
        level = df["level"].astype(str).to_numpy()
        text = df["text"].astype(str).to_numpy()
        t = df["t"].to_numpy(dtype=float)
        for i in range(len(df)):
            logged_abort = kind[i] == "log" and level[i] == "error" and \
                _ABORT_TEXT.search(text[i]) is not None
            termination = kind[i] == "info" and "TERMINATION" in text[i].upper()
            if logged_abort or termination:
                return AbortEvent(float(t[i]), text[i], s.source)
    return None
