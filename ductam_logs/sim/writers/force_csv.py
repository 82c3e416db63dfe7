"""The force rig's log of a simulated run as a CSV (``rig_force.csv``), as a lab records it.

One file per rig force stream (a run normally has at most one rig).

Two rigs (paper Sec. IV-B), chosen by :func:`rig_kind` from the rig stream's body name:

* digital scale (body without ``stand`` in its name): header ``time_s,force_g``; ``force_g`` is
  the reading in grams-force, ``fx / g0 * 1000`` (standard gravity ``g0`` = 9.80665 m/s^2, as
  the instruments use);
* thrust stand (body name containing ``stand``): header
  ``Time (s),ESC signal (µs),Thrust (kgf),Torque (N·m),Motor Electrical Speed (RPM)``;
  thrust ``fx / g0`` in kgf, torque ``tx``, the duct ESC's PWM and speed (duct 5, the stand's
  motor input, nearest fcu sample; the stand is set up with the motor's pole count, so its
  "electrical" speed column is the shaft rpm, signed).

Sign: + = the vehicle pushes on the rig (the schema's rig convention). Time: seconds since the
rig logger started, ``t - SimClocks.rig_start_s`` (the offset is in the ground truth only).
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ductam_logs.errors import SimError
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream
from ductam_logs.sim.result import SimResult
from ductam_logs.sim.writers._files import write_text_atomic
from ductam_logs.sim.writers._streams import find_stream, nearest_rows
from ductam_logs.sim.writers.ulog_px4 import pwm_us

__all__ = [
    "SCALE_HEADER",
    "STANDARD_GRAVITY",
    "STAND_HEADER",
    "RigKind",
    "force_csv_text",
    "rig_kind",
    "rig_stream",
    "rig_streams",
    "write_force_csv",
]

SCALE_HEADER = "time_s,force_g"
STAND_HEADER = ("Time (s),ESC signal (µs),Thrust (kgf),Torque (N·m),"
                "Motor Electrical Speed (RPM)")

FloatArray = npt.NDArray[np.float64]

#: Standard gravity g0 (m/s^2): scales and stands convert gram- / kilogram-force with it.
STANDARD_GRAVITY = 9.80665


class RigKind(StrEnum):
    """Which instrument logged the force."""

    SCALE = "scale"
    STAND = "stand"


def rig_streams(result: SimResult) -> tuple[Stream, ...]:
    """The rigs' non-empty force streams (usually none or one), in recording order."""
    return tuple(s for s in result.recording.rig if s.kind is StreamKind.FORCE and s.samples)


def rig_stream(result: SimResult) -> Stream | None:
    """The first rig force stream, or None when the run has no rig (or it recorded nothing)."""
    found = rig_streams(result)
    return found[0] if found else None


def rig_kind(stream: Stream) -> RigKind:
    """Thrust stand when the rig body's name contains ``stand``, else digital scale."""
    return RigKind.STAND if "stand" in stream.body.lower() else RigKind.SCALE


def _fmt(values: FloatArray, spec: str) -> npt.NDArray[np.str_]:
    out = np.char.mod(spec, np.where(np.isfinite(values), values, 0.0))
    return np.where(np.isfinite(values), out, "")


def _duct_nearest(result: SimResult, kind: StreamKind, cols: list[str], t: FloatArray,
                  ) -> FloatArray:
    s = find_stream(result.recording.fcu, kind)
    out = np.full((t.size, len(cols)), np.nan)
    if s is None or not s.samples:
        return out
    rows = nearest_rows(s.data["t"].to_numpy(np.float64), t, 0.1)
    ok = rows >= 0
    out[ok] = s.data[cols].to_numpy(np.float64)[rows[ok]]
    return out


def force_csv_text(result: SimResult, force: Stream | None = None) -> str:
    """The CSV text (``\\n`` line ends) of rig stream ``force`` (default: the first rig).

    Raises:
        SimError: the run has no rig force stream, or a sample precedes the rig logger start.
    """
    force = force if force is not None else rig_stream(result)
    if force is None:
        raise SimError("rig", "the run has no rig force stream to write")
    t = force.data["t"].to_numpy(np.float64)
    time_s = t - result.clocks.rig_start_s
    if time_s.size and time_s.min() < -1e-9:
        raise SimError("rig", f"force sample at sim t = {t.min():.3f} s precedes the rig logger "
                       f"start rig_start_s = {result.clocks.rig_start_s} s")
    g = STANDARD_GRAVITY
    fx = force.data["fx"].to_numpy(np.float64)
    if rig_kind(force) is RigKind.SCALE:
        cols = [_fmt(np.maximum(time_s, 0.0), "%.3f"), _fmt(fx / g * 1000.0, "%.1f")]
        header = SCALE_HEADER
    else:
        u = _duct_nearest(result, StreamKind.ACTUATORS, [f"u{i}" for i in range(1, 7)], t)
        pwm = pwm_us(u, result.truth.meta.vehicle)[:, 4]
        rpm = _duct_nearest(result, StreamKind.RPM, ["rpm5"], t)[:, 0]
        tq = force.data["tx"].to_numpy(np.float64)
        cols = [_fmt(np.maximum(time_s, 0.0), "%.4f"), _fmt(pwm, "%.0f"),
                _fmt(fx / g, "%.5f"), _fmt(tq, "%.5f"), _fmt(rpm, "%.0f")]
        header = STAND_HEADER
    rows = [",".join(r) for r in zip(*cols, strict=True)]
    return "\n".join([header, *rows]) + "\n"


def write_force_csv(result: SimResult, path: Path, force: Stream | None = None) -> Path:
    """Write :func:`force_csv_text` to ``path`` atomically; returns ``path``."""
    return write_text_atomic(Path(path), force_csv_text(result, force))
