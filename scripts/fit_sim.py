"""Re-fit the simulator's fitted parameters and say whether ``sim/params.py`` is up to date.

The calibration protocol is docs/sim_calibration.md. Two groups of fitted parameters:

1. closed form, from the paper's force rigs (no simulation): the duct thrust coefficients from
   the thrust stand's 1367 / 439 g-f, and the digital scale's span factor from 1372 / 1367;
2. by simulation, on the duct-mode figure-8 only (seeds 0..N-1 through the real pipeline:
   simulate -> write the lab's files -> load -> metrics): the open-arena body-torque gusts
   from the logged mean |pitch| (0.69 deg) and the gust force from the xy RMSE (6.2 cm). A
   parameter is up to date when its claim's measured mean lies in the claim's band; otherwise
   the script proposes ``x * target / measured`` (both figures grow about in proportion to
   their gust) and you re-run with ``--set NAME=VALUE`` until it is, then write the value
   into scripts' source of truth (scenarios/figure8.py OPEN_ARENA_AIR) and the record into
   docs/sim_calibration.md.

Everything else the quad mode does on the figure-8 is predicted from these.

3. ``--missions``: the mission references fitted by hand (a layout, not a SimParams value):
   the cart's push speed / length (contact 6.2 s, about 2 m) and the door's start / push
   speed (contact at 2.4 s, pushed 3.1 s), both flown with the paper's law alone in both
   modes; the drawer's and crate's planned force and reference (pull 2.5 s, push 1.5 s,
   approach 1 s; the quad mode's -12.4 / 34.9 deg), the planned force fed forward alike in
   both modes. The script runs those trials through the same pipeline and says whether
   each fitted claim's mean is still in its band (no proposal: the sweeps that set them are
   recorded in docs/sim_calibration.md; the two quad-mode pitches fail with the fair
   feed-forward and no re-fit passes them: they are recorded as model gaps in claims.toml,
   reported as such, and a pass of one would be reported as a stale record).

    PYTHONPATH=. python scripts/fit_sim.py [--seeds 3] [--jobs 2] [--set NAME=VALUE ...]
    PYTHONPATH=. python scripts/fit_sim.py --missions [--seeds 3]

Exit code 0: up to date; 1: a parameter should change (the proposal is printed).
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

G0 = 9.80665e-3  # N per g-f


def _closed_form() -> list[tuple[str, float, float, bool]]:
    from ductam_logs.sim.params import DEFAULT_PARAMS
    from ductam_logs.sim.scenarios.force_rig import SCALE_CALIBRATION

    act = DEFAULT_PARAMS.actuators
    rpm2 = act.duct_max_rpm ** 2
    rows = []
    for name, have, force_g in (("actuators.duct_push_k_n_per_rpm2", act.duct_push_k_n_per_rpm2,
                                 1367.0),
                                ("actuators.duct_pull_k_n_per_rpm2", act.duct_pull_k_n_per_rpm2,
                                 439.0)):
        want = force_g * G0 / (2.0 * rpm2)
        rows.append((name, have, want, abs(have / want - 1.0) < 5e-3))
    want = 1372.0 / 1367.0
    rows.append(("force_rig.SCALE_CALIBRATION", SCALE_CALIBRATION, want,
                 abs(SCALE_CALIBRATION / want - 1.0) < 5e-4))
    return rows


def _figure8(seeds: int, jobs: int, overrides: dict[str, float]) -> list[dict[str, Any]]:
    import numpy as np

    from ductam_logs.experiments import Experiment, run_experiments
    from ductam_logs.metrics.claims import load_claims
    from ductam_logs.sim.scenarios.figure8 import OPEN_ARENA_AIR

    exp = Experiment("figure8", "duct", overrides=tuple(sorted(overrides.items())))
    results = run_experiments((exp,), seeds=range(seeds), jobs=jobs, keep=False)
    bad = [r.error for r in results if not r.ok]
    if bad:
        raise SystemExit(f"error: figure8: {bad[0]}")
    claims = {c.id: c for c in load_claims()}
    rows = []
    for cid, metric, factor, param in (
            ("figure8.mean_abs_pitch.duct", "mean_abs_pitch_deg", 1.0, "gust_torque_std_n_m"),
            ("figure8.rmse_xy.duct", "tracking_rmse_xy_m", 100.0, "gust_force_std_n")):
        c = claims[cid]
        vals = np.array([float(r.metrics[metric]) * factor for r in results])
        mean = float(vals.mean())
        sd = float(vals.std(ddof=1)) if vals.size > 1 else math.nan
        lo, hi = c.tolerance.band(c.value)
        have = float(overrides.get(param, OPEN_ARENA_AIR[param]))
        rows.append({"claim": cid, "target": c.value, "unit": c.unit, "mean": mean, "sd": sd,
                     "runs": [round(float(v), 4) for v in vals], "band": (lo, hi),
                     "parameter": param, "value": have, "ok": lo <= mean <= hi,
                     "proposal": have * c.value / mean if mean > 0 else math.nan})
    return rows


#: (scenario, mode, claim ids) of the hand-fitted mission references and planned forces
#: (docs/sim_calibration.md).
MISSION_FITS = (
    ("cart", "duct", ("cart.duct.contact_duration", "cart.duct.displacement")),
    ("door", "duct", ("door.duct.time_to_contact", "door.duct.push_duration")),
    ("drawer", "duct", ("drawer.duct.pull_duration",)),
    ("drawer", "quad", ("drawer.quad.pitch",)),
    ("crate", "duct", ("crate.duct.push_duration", "crate.duct.time_to_contact")),
    ("crate", "quad", ("crate.quad.pitch",)),
)


def _missions(seeds: int, jobs: int) -> list[dict[str, Any]]:
    import numpy as np

    from ductam_logs.experiments import Experiment, run_experiments
    from ductam_logs.metrics.claims import load_claims

    claims = {c.id: c for c in load_claims()}
    rows = []
    for scenario, mode, ids in MISSION_FITS:
        results = run_experiments((Experiment(scenario, mode),), seeds=range(seeds),
                                  jobs=jobs, keep=False)
        bad = [r.error for r in results if not r.ok]
        if bad:
            raise SystemExit(f"error: {scenario} {mode}: {bad[0]}")
        for cid in ids:
            c = claims[cid]
            assert c.metric is not None
            vals = np.array([float(r.metrics[c.metric]) * c.factor for r in results])
            lo, hi = c.tolerance.band(c.value)
            mean = float(vals.mean())
            rows.append({"claim": cid, "target": c.value, "unit": c.unit, "mean": mean,
                         "sd": float(vals.std(ddof=1)) if vals.size > 1 else math.nan,
                         "runs": [round(float(v), 3) for v in vals], "band": (lo, hi),
                         "parameter": c.parameter or "-", "ok": lo <= mean <= hi})
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=3, help="figure-8 seeds 0..N-1 (default 3)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="evaluate with this simulator override (a proposed value)")
    ap.add_argument("--missions", action="store_true",
                    help="check the hand-fitted mission references (cart, door, drawer, "
                         "crate) instead")
    args = ap.parse_args(argv)
    if args.missions:
        good = True
        print(f"mission references (seeds 0-{args.seeds - 1}):")
        from ductam_logs.metrics.claims import load_claims

        gaps = {c.id: c.model_gap for c in load_claims() if c.model_gap is not None}
        for row in _missions(args.seeds, args.jobs):
            gap = row["claim"] in gaps
            # a recorded model gap must still fail: its pass means the record is stale
            fine = row["ok"] != gap
            good &= fine
            state = ("up to date" if row["ok"] and not gap else
                     "known model gap (claims.toml model_gap)" if gap and not row["ok"] else
                     "STALE: passes although claims.toml records a model gap" if gap else
                     "STALE")
            print(f"  {row['claim']}: target {row['target']:g} {row['unit']}, measured "
                  f"{row['mean']:.4g} (sd {row['sd']:.3g}; runs {row['runs']}), band "
                  f"[{row['band'][0]:.4g}, {row['band'][1]:.4g}]; {row['parameter']}: "
                  f"{state}")
        print("mission references are up to date" if good else
              "mission references are NOT up to date")
        return 0 if good else 1
    overrides = {}
    for item in args.set:
        name, _, value = item.partition("=")
        overrides[name.strip()] = float(value)
    ok = True
    print("closed form (force rigs):")
    for name, have, want, good in _closed_form():
        ok &= good
        print(f"  {name}: params {have:.6g}, fit {want:.6g}: {'up to date' if good else 'STALE'}")
    print(f"duct-mode figure-8, seeds 0-{args.seeds - 1}"
          + (f", overrides {overrides}" if overrides else "") + ":")
    for row in _figure8(args.seeds, args.jobs, overrides):
        ok &= row["ok"]
        state = "up to date" if row["ok"] else f"STALE: propose {row['parameter']} = " \
                                                f"{row['proposal']:.4g}"
        print(f"  {row['claim']}: target {row['target']:g} {row['unit']}, measured "
              f"{row['mean']:.4g} (sd {row['sd']:.3g}; runs {row['runs']}), band "
              f"[{row['band'][0]:.4g}, {row['band'][1]:.4g}]; {row['parameter']} = "
              f"{row['value']:.4g}: {state}")
    print("params.py is up to date" if ok else "params.py is NOT up to date")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
