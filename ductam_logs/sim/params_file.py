"""``PARAMS.toml`` (written by ``ductam-report calibrate``) -> simulator overrides.

A frozen :class:`ParamsFile` of the overridable values; :func:`with_params_file` returns
simulator parameters with them applied. The file's ``[parameters.NAME]`` tables each carry
``value`` and ``unit``; only the names of :data:`FIELDS` are accepted (anything else is an error
naming the key) and each unit must match. The other tables (``[tool]``, ``[assumed]``,
``[fits]``) are provenance and are not read here.
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

from ductam_logs.errors import SimError
from ductam_logs.sim.params import SimParams, with_overrides

__all__ = ["FIELDS", "ParamsFile", "load_params_file", "with_params_file"]

#: Accepted parameter -> (simulator override name, unit).
FIELDS = MappingProxyType({
    "duct_push_k_n_per_rpm2": ("actuators.duct_push_k_n_per_rpm2", "N/rpm^2"),
    "duct_pull_k_n_per_rpm2": ("actuators.duct_pull_k_n_per_rpm2", "N/rpm^2"),
    "duct_tau_s": ("actuators.duct_tau_s", "s"),
    "rotor_k_n_per_rpm2": ("actuators.rotor_k_n_per_rpm2", "N/rpm^2"),
    "mass_kg": ("body.mass_kg", "kg"),
})
_TOP = frozenset({"tool", "parameters", "assumed", "fits"})


@dataclass(frozen=True)
class ParamsFile:
    """The values of one PARAMS.toml (None = not in the file, the simulator's default stays).

    Attributes:
        path: the file; sha256: of its bytes (for the trial's provenance).
        duct_push_k_n_per_rpm2 / duct_pull_k_n_per_rpm2: per fan, N/rpm^2.
        duct_tau_s: duct spool-up time constant, s.
        rotor_k_n_per_rpm2: per rotor, N/rpm^2.
        mass_kg: vehicle mass, kg.
    """

    path: Path
    sha256: str
    duct_push_k_n_per_rpm2: float | None = None
    duct_pull_k_n_per_rpm2: float | None = None
    duct_tau_s: float | None = None
    rotor_k_n_per_rpm2: float | None = None
    mass_kg: float | None = None

    def overrides(self) -> dict[str, float]:
        """Simulator override names (``section.field``) -> values of the parameters set."""
        return {FIELDS[k][0]: v for k in FIELDS
                if (v := getattr(self, k)) is not None}

    def provenance(self) -> str:
        """One line for the trial's notes: which file and which values."""
        vals = ", ".join(f"{k} = {getattr(self, k):.6g}" for k in FIELDS
                         if getattr(self, k) is not None)
        return f"parameters from {self.path} (sha256 {self.sha256[:12]}): {vals}"


def load_params_file(path: str | Path) -> ParamsFile:
    """Read and check a PARAMS.toml.

    Raises:
        SimError: unreadable file or TOML, an unknown table or parameter name, a missing or
            non-finite / non-positive ``value``, or a unit that is not the expected one.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
        doc = tomllib.loads(raw.decode("utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise SimError(p, f"cannot read parameters file: {err}") from err
    unknown = sorted(set(doc) - _TOP)
    if unknown:
        raise SimError(p, f"unknown table {unknown[0]!r}; known: {', '.join(sorted(_TOP))}")
    params = doc.get("parameters", {})
    if not isinstance(params, dict):
        raise SimError(p, "[parameters] must be a table")
    values: dict[str, float] = {}
    for key, entry in params.items():
        if key not in FIELDS:
            raise SimError(p, f"unknown parameter {key!r}; known: {', '.join(FIELDS)}")
        if not isinstance(entry, dict) or "value" not in entry:
            raise SimError(p, f"parameters.{key}: expected a table with 'value' and 'unit'")
        value = entry["value"]
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(float(value)) or float(value) <= 0:
            raise SimError(p, f"parameters.{key}.value: expected a finite number > 0, "
                           f"got {value!r}")
        unit = FIELDS[key][1]
        if entry.get("unit", unit) != unit:
            raise SimError(p, f"parameters.{key}.unit: expected {unit!r}, "
                           f"got {entry.get('unit')!r}")
        values[key] = float(value)
    return ParamsFile(path=p.resolve(), sha256=hashlib.sha256(raw).hexdigest(), **values)


def with_params_file(params: SimParams, pf: ParamsFile) -> SimParams:
    """``params`` with the file's values applied (the same checks as ``--set``)."""
    return with_overrides(params, pf.overrides())
