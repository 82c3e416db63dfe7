"""File names of every report output: the one place they are made.

A trial's outputs are ``<stem>.html`` and ``<stem>.rrd``, beside the campaign's own files
(``index.html``, ``metrics.csv``, ``metrics.parquet``, ``check.json``); a comparison of trials is
``compare-<stem>-vs-<stem>[...].html``. ``report`` makes the stems from the trial names and
``campaign`` its trial keys from the trial directories, both with :func:`unique_stems`, the one
collision-avoiding rule. The stems of one run are

* safe: :func:`~ductam_logs.reports.escape.safe_name` (ASCII letters, digits, ``. _ -``);
* clear of the run's own files: a stem equal to a reserved name (``index``, ...) or starting
  with the comparison prefix gets ``-trial`` appended (``index`` -> ``index-trial``,
  ``compare-a-vs-b`` -> ``compare-a-vs-b-trial``);
* distinct, ignoring case (case-insensitive file systems): the second and later of equal stems
  get ``-2``, ``-3``, ... skipping every suffix another trial's stem already takes, so ``x``,
  ``x``, ``x-2`` become ``x``, ``x-3``, ``x-2`` and no page is overwritten.

The stems keep the input order; the same inputs always give the same stems.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum
from typing import Final

from ductam_logs.reports.escape import safe_name

__all__ = ["COMPARISON_PREFIX", "RESERVED_STEMS", "Output", "comparison_file", "trial_file",
           "unique_stems"]

#: Stems of the files a campaign writes itself (compared case-insensitively).
RESERVED_STEMS: Final = frozenset({"index", "metrics", "check"})
#: Comparison pages are ``compare-<a>-vs-<b>.html``; no trial stem may start like that.
COMPARISON_PREFIX: Final = "compare-"


class Output(StrEnum):
    """A per-trial output format (the ``--format`` names) and its file suffix."""

    HTML = "html"
    RERUN = "rerun"

    @property
    def suffix(self) -> str:
        return ".html" if self is Output.HTML else ".rrd"


def trial_file(stem: str, output: Output) -> str:
    """``<stem>.html`` / ``<stem>.rrd`` (the stem made safe)."""
    return safe_name(stem) + output.suffix


def comparison_file(stems: Sequence[str]) -> str:
    """``compare-<a>-vs-<b>[...].html`` of the trials' stems: each at most 40 characters, the
    first four named and the rest counted, so the name stays bounded."""
    names = "-vs-".join(safe_name(s, 40) for s in stems[:4])
    more = f"-and-{len(stems) - 4}-more" if len(stems) > 4 else ""
    return f"{COMPARISON_PREFIX}{names}{more}.html"


def _clear(stem: str) -> str:
    low = stem.lower()
    if low in RESERVED_STEMS or low.startswith(COMPARISON_PREFIX):
        return f"{stem}-trial"
    return stem


def unique_stems(names: Sequence[str], limit: int = 120) -> list[str]:
    """One safe, distinct, non-reserved file stem per name, in order (see the module doc)."""
    base = [_clear(safe_name(n, limit)) for n in names]
    taken = {b.lower() for b in base}
    used: set[str] = set()
    out = []
    for stem in base:
        if stem.lower() not in used:
            used.add(stem.lower())
            out.append(stem)
            continue
        n = 2
        while f"{stem}-{n}".lower() in taken | used:
            n += 1
        candidate = f"{stem}-{n}"
        used.add(candidate.lower())
        out.append(candidate)
    return out
