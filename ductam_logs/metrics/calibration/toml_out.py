"""PARAMS.toml text of a :class:`~ductam_logs.metrics.calibration.Calibration`.

Layout: ``[tool]`` (name, version, command), ``[parameters.NAME]`` (the fitted values the
simulator reads: ``value``, ``unit``, ``stderr``, ``ci95``, ``samples``, ``sources``,
``method``), ``[assumed.NAME]`` (values taken as given), ``[[fits]]`` (per-trial diagnostics).
``rotor_k_over_mass`` is written under ``[fits.ratio]``, not ``[parameters]``: it is not a
simulator parameter.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

from ductam_logs.metrics.calibration import Calibration
from ductam_logs.metrics.calibration.estimate import Estimate

__all__ = ["SIM_PARAMETERS", "to_toml"]

#: Names written under [parameters] (what ``simulate --params`` reads).
SIM_PARAMETERS = ("duct_push_k_n_per_rpm2", "duct_pull_k_n_per_rpm2", "duct_tau_s",
                  "rotor_k_n_per_rpm2", "mass_kg")


def _s(text: str) -> str:
    return json.dumps(text, ensure_ascii=False)


def _table(header: str, e: Estimate) -> list[str]:
    return ["", f"[{header}.{e.name}]", f"value = {e.value!r}", f"unit = {_s(e.unit)}",
            f"stderr = {e.stderr!r}", f"ci95 = [{e.ci95[0]!r}, {e.ci95[1]!r}]",
            f"samples = {e.samples}",
            f"sources = [{', '.join(_s(s) for s in e.sources)}]", f"method = {_s(e.method)}"]


def to_toml(cal: Calibration, version: str, trials: Sequence[str]) -> str:
    """The PARAMS.toml text (module docstring)."""
    lines = [f"# written by ductam-logs {version}: ductam-report calibrate",
             "# fitted values are calibrations from these trials, not reproductions",
             "", "[tool]", 'name = "ductam-logs"', f"version = {_s(version)}",
             'command = "calibrate"', f"trials = [{', '.join(_s(t) for t in trials)}]"]
    if cal.warnings:
        lines.append(f"warnings = [{', '.join(_s(w) for w in cal.warnings)}]")
    for e in cal.parameters:
        if e.name in SIM_PARAMETERS:
            lines += _table("parameters", e)
    for e in cal.assumed:
        lines += _table("assumed", e)
    for e in cal.parameters:
        if e.name not in SIM_PARAMETERS:
            lines += _table("fits.ratio", e)
    for note in cal.fits:
        lines += ["", "[[fits.trial]]", f"trial = {_s(note.trial)}", f"kind = {_s(note.kind)}"]
        lines += [f"{k} = {float(v)!r}" for k, v in note.values.items()]
    return "\n".join(lines) + "\n"
