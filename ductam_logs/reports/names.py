"""File names of every report output: the one place they are made.

A trial's outputs are ``<stem>.html`` and ``<stem>.rrd``; a comparison of trials is
``compare-<stem>-vs-<stem>[...].html``. Stems are file-name safe (:func:`~.escape.safe_name`);
``report`` makes them from the trial names (:func:`unique_stems`), ``campaign`` uses its
trial keys (already safe and unique).
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum

from ductam_logs.reports.escape import safe_name

__all__ = ["Output", "comparison_file", "trial_file", "unique_stems"]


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
    return f"compare-{names}{more}.html"


def unique_stems(names: Sequence[str]) -> list[str]:
    """Safe stems of trial names, the repeats numbered (``a``, ``a-2``, ...)."""
    seen: dict[str, int] = {}
    out = []
    for n in (safe_name(x) for x in names):
        k = seen.get(n, 0)
        seen[n] = k + 1
        out.append(n if k == 0 else f"{n}-{k + 1}")
    return out
