"""``ductam-report inspect PATH... [--json]``: what each source holds."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ductam_logs.errors import DuctamError

if TYPE_CHECKING:  # the model pulls in numpy, pandas and scipy: only when the command runs
    from ductam_logs.model.trial import Stream, Trial

EXAMPLES = """\
examples:
  ductam-report inspect flight.ulg
  ductam-report inspect trials/cart-duct-s0            # a directory with trial.toml
  ductam-report inspect mocap.csv onboard.mcap --json

exit codes: 0 every path was read; 2 a path could not be read at all
(one line 'error: PATH: reason' on stderr per unreadable path).
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "inspect", help="list streams, samples, rates, gaps and warnings of log files",
        description="List per source its format, streams (body, samples, time span, rate), "
                    "gaps, dropouts and data-quality warnings.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("paths", nargs="+", metavar="PATH",
                   help="log file, bag directory, trial directory or trial.toml")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--format", dest="fmt", default=None,
                   help="force a parser for bare files (default: detect)")
    p.set_defaults(func=run)


@dataclass(frozen=True)
class StreamSummary:
    """One stream as ``inspect`` reports it (times in s on the trial clock)."""

    name: str
    body: str
    topic: str
    samples: int
    t_start_s: float | None
    t_end_s: float | None
    rate_hz: float | None

    @staticmethod
    def of(stream: Stream) -> StreamSummary:
        import numpy as np

        t = stream.data["t"].to_numpy()
        rate = None
        if t.size > 1:
            dt = np.diff(np.unique(t))
            med = float(np.median(dt)) if dt.size else 0.0
            rate = round(1.0 / med, 3) if med > 0 else None
        return StreamSummary(
            name=stream.kind.value, body=stream.body, topic=stream.topic, samples=int(t.size),
            t_start_s=float(t[0]) if t.size else None, t_end_s=float(t[-1]) if t.size else None,
            rate_hz=rate,
        )


def summarize(trial: Trial) -> list[dict[str, Any]]:
    """One JSON-ready dict per source of ``trial``."""
    out = []
    for info in trial.sources:
        streams = [StreamSummary.of(s) for s in trial.streams if s.source == info.id]
        issues = [i for i in trial.issues if i.source in (info.id, info.path)]
        out.append({
            "path": info.path,
            "format": info.format,
            "role": info.role,
            "clock": {"source_clock": info.clock.source_clock, "offset_s": info.clock.offset_s},
            "streams": [s.__dict__ for s in streams],
            "warnings": [
                {"kind": i.kind.value, "stream": i.stream, "count": i.count,
                 "t_start_s": i.t_start_s, "duration_s": i.duration_s, "message": i.message}
                for i in issues
            ],
        })
    return out


def _fmt(v: float | None, digits: int = 3) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def _print_text(sources: list[dict[str, Any]]) -> None:
    for src in sources:
        print(f"{src['path']}  [{src['format']}]  clock {src['clock']['source_clock']} "
              f"offset {src['clock']['offset_s']:+.6f} s")
        if not src["streams"]:
            print("  (no streams)")
        for s in src["streams"]:
            label = f"{s['name']}" + (f" ({s['body']})" if s["body"] else "")
            print(f"  {label:<32} {s['samples']:>8} samples  "
                  f"{_fmt(s['t_start_s'])} .. {_fmt(s['t_end_s'])} s  "
                  f"{_fmt(s['rate_hz'], 1):>7} Hz  {s['topic']}")
        for w in src["warnings"]:
            print(f"  warning: {w['kind']}: {w['message']}")


def run(args: argparse.Namespace) -> int:
    from ductam_logs.parsers.loader import load

    sources: list[dict[str, Any]] = []
    failed = 0
    for raw in args.paths:
        try:
            trial = load(Path(raw), format=args.fmt)
        except DuctamError as err:
            print(f"error: {err}", file=sys.stderr)
            failed += 1
            continue
        sources.extend(summarize(trial))
    if args.json:
        print(json.dumps({"sources": sources}, indent=1, allow_nan=False, default=str))
    elif sources:
        _print_text(sources)
    return 2 if failed else 0
