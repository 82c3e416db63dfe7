"""``ductam-report calibrate TRIAL... --out PARAMS.toml``: simulator parameters from real logs."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ductam_logs.cli.allow_root import add_allow_root
from ductam_logs.errors import terminal_text

EXAMPLES = """\
examples:
  ductam-report calibrate rig-stand/ rig-scale/ hover-1/ --out PARAMS.toml
  ductam-report calibrate rig-stand/ figure8/ --mass-kg 1.02 --out PARAMS.toml
  ductam-report simulate figure8 --mode duct --params PARAMS.toml

Rig trials (a force-csv scale or thrust-stand source, duct RPM in the flight log) give the
duct thrust coefficients (push, pull) and spool-up time constant; flight trials give k_r / m
from their hover samples, hence the rotor coefficient (mass assumed: --mass-kg, else the
trial's [vehicle] mass_kg) or the mass (--rotor-k given). See docs/calibration.md.

exit codes: 0 written; 2 bad input (a force-rig trial without a force source, nothing to fit).
"""


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "calibrate", help="fit duct/rotor coefficients, spool-up and mass from real logs",
        description="Fit the simulator's vehicle parameters from a lab's own force-rig and "
                    "hover logs, with bootstrap uncertainty, into a PARAMS.toml.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("trials", nargs="+", type=Path, metavar="TRIAL",
                   help="trial directories or trial.toml files")
    p.add_argument("--out", type=Path, required=True, metavar="PARAMS.toml")
    p.add_argument("--mass-kg", type=float, default=None, metavar="KG",
                   help="vehicle mass to assume (default: the trial's [vehicle] mass_kg)")
    p.add_argument("--rotor-k", type=float, default=None, metavar="N_PER_RPM2",
                   help="assume this rotor coefficient and fit the mass instead")
    p.add_argument("--bootstrap", type=int, default=200, metavar="N",
                   help="bootstrap replicates per fit (default 200)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    add_allow_root(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ductam_logs import __version__
    from ductam_logs.atomic import write_text_atomic
    from ductam_logs.errors import UsageError
    from ductam_logs.metrics.calibration import CalibrationInput, calibrate
    from ductam_logs.metrics.calibration.toml_out import to_toml
    from ductam_logs.parsers.loader import load

    if args.bootstrap < 20:
        raise UsageError("--bootstrap", f"need at least 20 replicates, got {args.bootstrap}")
    for name in ("mass_kg", "rotor_k"):
        value = getattr(args, name)
        if value is not None and not value > 0:
            raise UsageError(f"--{name.replace('_', '-')}", f"must be > 0, got {value}")
    inputs = [CalibrationInput(str(p), load(p, allow_roots=args.allow_root)) for p in args.trials]
    cal = calibrate(inputs, mass_kg=args.mass_kg, rotor_k_n_per_rpm2=args.rotor_k,
                    replicates=args.bootstrap, seed=args.seed)
    write_text_atomic(args.out, to_toml(cal, __version__, [str(p) for p in args.trials]))
    if not getattr(args, "quiet", False):
        for e in cal.parameters:
            lo, hi = e.ci95
            print(f"{e.name} = {e.value:.6g} {e.unit} (95 % {lo:.6g} .. {hi:.6g}, "
                  f"{e.samples} samples)")
        for e in cal.assumed:
            print(f"{e.name} = {e.value:.6g} {e.unit} (assumed: {terminal_text(e.sources[0])})")
        for w in cal.warnings:
            print(f"warning: {terminal_text(w)}")
        print(f"{terminal_text(args.out)}: written")
    return 0
