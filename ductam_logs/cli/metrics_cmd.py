"""``ductam-report metrics TRIAL... [--json]``: the paper's metrics of each trial."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ductam_logs.metrics.summary import MetricOptions
    from ductam_logs.model.trial import Trial

from ductam_logs.cli.allow_root import add_allow_root
from ductam_logs.cli.vehicle_opt import add_vehicle, with_vehicle
from ductam_logs.errors import terminal_text

EXAMPLES = """\
examples:
  ductam-report metrics trials/figure8-duct-s0
  ductam-report metrics flight.ulg --json
  ductam-report metrics trials/* --window 5 35 --position flight_log

JSON: {"schema": "ductam-metrics/2", "trials": [{"trial", "task", "mode", "mode_reason",
"mode_from" (manifest, or the mode_source it was derived from), "outcome", "vehicle",
"metrics": {...}}]}; metrics.provenance[name] says which streams, method and assumptions each
value rests on;
the metric names, units and meanings are the metric catalog's (docs/metrics.md):
tracking_rmse_xy_m, mean_abs_pitch_deg, contact_duration_s, duct_rpm_mean, max_push_force_g, ...;
a metric that does not apply is null and metrics.null_reasons[name] says why.

Before any metric the sources' clocks are aligned onto the flight log by cross-correlating
height and speed (reported under metrics.alignment); --no-align skips it.
Tracking uses the mocap's vehicle pose when there is one (after alignment), else the flight
log's estimate (--position chooses).

exit codes: 0 metrics computed; 2 a trial could not be read.
"""

def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "metrics", help="compute the paper's metrics of trials",
        description="Align each trial's sources in time, then compute tracking RMSE, mean "
                    "|pitch| (Eq. 17), mode segments, contacts, duct RPM profiles, force-rig "
                    "figures and task outcomes.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("trials", nargs="+", metavar="TRIAL",
                   help="trial directory, trial.toml or a bare log file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--window", nargs=2, type=float, metavar=("START_S", "END_S"),
                   help="time window on the trial clock (default: per task)")
    p.add_argument("--position", choices=("auto", "mocap", "flight_log", "onboard"),
                   default="auto", help="vehicle position stream for tracking (default: auto)")
    p.add_argument("--no-align", action="store_true", help="do not align the sources' clocks")
    add_allow_root(p)
    add_vehicle(p)
    p.set_defaults(func=run)


def trial_entry(trial: Trial, window: tuple[float, float] | None = None,
                options: MetricOptions | None = None) -> dict[str, Any]:
    """One entry of the ``trials`` list: trial, task, mode (null when unknown, and
    ``mode_reason`` why), outcome, vehicle, metrics."""
    from ductam_logs.metrics.summary import compute_metrics
    from ductam_logs.model.trial import Mode

    m = compute_metrics(trial, window, options)
    mode = m.mode.value if m.mode.value in ("duct", "quad", "mixed") else None
    doc = m.to_json_dict()
    stated = trial.meta.mode is not Mode.UNKNOWN
    return {"trial": m.trial, "task": m.task.value, "mode": mode,
            "mode_reason": None if mode else m.mode_reason,
            "mode_from": "manifest" if stated else doc.get("mode_source"),
            "outcome": doc["outcome"],
            "vehicle": doc["vehicle"], "metrics": doc}


#: How a mode the manifest does not state was derived (``mode_source`` values), for the header.
_DERIVED_MODE = {"events": "the log's mode events", "duct_rpm": "the duct RPM (ESC 5-6)",
                 "duct_command": "the duct commands (outputs 5-6)"}


def _mode_basis(source: str | None) -> str:
    """`` (derived from ...)`` after a mode the manifest does not state; empty when it does."""
    if source == "manifest":
        return ""
    return f" (derived from {_DERIVED_MODE.get(str(source), str(source))}, not stated)"


def _text(entry: dict[str, Any]) -> str:
    from ductam_logs.metrics.catalog import View, reason, scalar, viewed

    met = entry["metrics"]
    mode = (f"mode={entry['mode']}{_mode_basis(entry.get('mode_from'))}" if entry["mode"]
            else f"mode unknown ({entry.get('mode_reason') or 'not stated'})")
    lines = [f"{entry['trial']}  task={entry['task']}  {mode}"]
    out = met.get("outcome") or {}
    done = {True: "done", False: "NOT done", None: "unknown"}[out.get("task_done")]
    lines.append(f"  outcome: task {done}" + (" (aborted)" if out.get("aborted") else "")
                 + f": {out.get('reason', '')}")
    veh = met.get("vehicle") or {}
    if veh.get("from") != "manifest":
        lines.append(f"  vehicle: assumed (DuctAM's defaults, mass {veh.get('mass_kg')} kg): "
                     "the manifest states no vehicle")
    for note in met.get("notes") or []:  # the window and what limits it (docs/metrics.md)
        if str(note).startswith(("window", "tracking window")):
            lines.append(f"  {note}")
    for src in met["alignment"]["sources"]:
        if src["offset_s"] is None:
            lines.append(f"  align {src['source']}: not aligned ({src['reason']})")
        else:
            state = "applied" if src["applied"] else f"NOT applied: {src['reason']}"
            lines.append(f"  align {src['source']}: {src['offset_s']:+.4f} s "
                         f"(peak {src['peak']:.3f}, ambiguity {src['ambiguity']:.3f}) {state}")
    for d in viewed(View.CLI):
        v = scalar(met, d.name)
        if v is None:
            lines.append(f"  {d.label:24s} -   ({reason(met, d.name)})")
        elif isinstance(v, float):
            lines.append(f"  {d.label:24s} {d.text(v)}")
        else:
            lines.append(f"  {d.label:24s} {v}")
    contacts = met.get("contacts")
    if contacts:
        lines.append(f"  contacts ({met.get('contact_method')}):")
        lines.extend(f"    {c['start_s']:8.3f} - {c['end_s']:8.3f} s  ({c['duration_s']:.3f} s)"
                     for c in contacts)
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    import ductam_logs
    from ductam_logs.metrics.base import PositionPreference
    from ductam_logs.metrics.catalog import SCHEMA
    from ductam_logs.metrics.summary import MetricOptions

    options = MetricOptions(align=not args.no_align, position=PositionPreference(args.position))
    window = (float(args.window[0]), float(args.window[1])) if args.window else None
    entries = [trial_entry(with_vehicle(ductam_logs.load(path, allow_roots=args.allow_root),
                                        args.vehicle, path), window, options)
               for path in args.trials]
    if args.json:
        print(json.dumps({"schema": SCHEMA, "trials": entries}, indent=1, allow_nan=False))
    else:
        text = "\n\n".join(_text(e) for e in entries)
        print("\n".join(terminal_text(line) for line in text.split("\n")))
    return 0
