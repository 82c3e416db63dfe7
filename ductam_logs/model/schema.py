"""Fixed columns of every time-series stream (the single source of truth of docs/schema.md).

Every stream is a :class:`pandas.DataFrame` whose columns are exactly those listed here, in this
order. ``t`` is the trial clock in seconds (float64). Numeric columns are float64 in SI units;
a value the source does not have is NaN (the column is still there). Frames: world z up, body FLU,
quaternions (w, x, y, z) body to world, Euler ZYX (see :mod:`ductam_logs.model.frames`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from functools import cache
from types import MappingProxyType
from typing import Final

import numpy as np
import numpy.typing as npt
import pandas as pd

from ductam_logs.errors import ModelError

__all__ = ["COLUMNS", "Column", "StreamKind", "check_times", "column_index", "empty_frame",
           "make_frame", "validate_frame"]


class StreamKind(StrEnum):
    """Names of the time-series streams of a trial."""

    POSITION = "position"
    ATTITUDE = "attitude"
    ANGULAR_VELOCITY = "angular_velocity"
    ACCELERATION = "acceleration"
    REFERENCE = "reference"
    ATTITUDE_REFERENCE = "attitude_reference"
    RATE_REFERENCE = "rate_reference"
    ACTUATORS = "actuators"
    RPM = "rpm"
    FORCE = "force"
    MARKERS = "markers"
    EVENTS = "events"
    INNOVATIONS = "innovations"
    INNOVATION_TEST_RATIOS = "innovation_test_ratios"
    VIBRATION = "vibration"


@dataclass(frozen=True)
class Column:
    """One column: name, unit (``""`` for dimensionless, ``"text"`` for strings), meaning."""

    name: str
    unit: str
    doc: str

    @property
    def is_text(self) -> bool:
        return self.unit == "text"


def _cols(*spec: tuple[str, str, str]) -> tuple[Column, ...]:
    return (Column("t", "s", "trial clock"), *(Column(*s) for s in spec))


_XYZ_W = (("x", "m", "world x"), ("y", "m", "world y"), ("z", "m", "world z (up)"))
_V_W = (("vx", "m/s", "world velocity x"), ("vy", "m/s", "world velocity y"),
        ("vz", "m/s", "world velocity z"))
_Q = (("qw", "", "quaternion w, body FLU to world"), ("qx", "", "quaternion x"),
      ("qy", "", "quaternion y"), ("qz", "", "quaternion z"))
_EUL = (("roll", "rad", "ZYX roll phi"), ("pitch", "rad", "ZYX pitch theta (+ = thrust forward)"),
        ("yaw", "rad", "ZYX yaw psi"))

COLUMNS: Final[Mapping[StreamKind, tuple[Column, ...]]] = MappingProxyType({
    StreamKind.POSITION: _cols(*_XYZ_W, *_V_W),
    StreamKind.ATTITUDE: _cols(*_Q, *_EUL),
    StreamKind.ANGULAR_VELOCITY: _cols(
        ("wx", "rad/s", "body FLU rate about x"), ("wy", "rad/s", "body FLU rate about y"),
        ("wz", "rad/s", "body FLU rate about z")),
    StreamKind.ACCELERATION: _cols(
        ("ax", "m/s^2", "body FLU specific force x (IMU, gravity included)"),
        ("ay", "m/s^2", "body FLU specific force y"), ("az", "m/s^2", "body FLU specific force z")),
    StreamKind.REFERENCE: _cols(
        *_XYZ_W, *_V_W,
        ("ax", "m/s^2", "world acceleration setpoint x"),
        ("ay", "m/s^2", "world acceleration setpoint y"),
        ("az", "m/s^2", "world acceleration setpoint z"),
        ("yaw", "rad", "yaw setpoint"), ("yaw_rate", "rad/s", "yaw-rate setpoint")),
    StreamKind.ATTITUDE_REFERENCE: _cols(
        *_Q, *_EUL,
        ("thrust_x", "", "normalized body thrust setpoint x (ducts, -1..1)"),
        ("thrust_y", "", "normalized body thrust setpoint y"),
        ("thrust_z", "", "normalized body thrust setpoint z (rotors, 0..1)")),
    StreamKind.RATE_REFERENCE: _cols(
        ("wx", "rad/s", "body FLU rate setpoint about x"),
        ("wy", "rad/s", "body FLU rate setpoint about y"),
        ("wz", "rad/s", "body FLU rate setpoint about z")),
    StreamKind.ACTUATORS: _cols(
        *((f"u{i}", "", f"normalized command, rotor {i} (0..1)") for i in range(1, 5)),
        ("u5", "", "normalized command, duct 5 (-1..1, negative = reversed)"),
        ("u6", "", "normalized command, duct 6 (-1..1, negative = reversed)")),
    StreamKind.RPM: _cols(
        *((f"rpm{i}", "rpm", f"rotor {i} speed") for i in range(1, 5)),
        ("rpm5", "rpm", "duct 5 speed, signed (negative = reversed, pull)"),
        ("rpm6", "rpm", "duct 6 speed, signed (negative = reversed, pull)")),
    StreamKind.FORCE: _cols(
        ("fx", "N", "measured interaction force x (sensor axes; rigs: + = vehicle pushes)"),
        ("fy", "N", "measured force y"), ("fz", "N", "measured force z"),
        ("tx", "N m", "measured torque x"), ("ty", "N m", "measured torque y"),
        ("tz", "N m", "measured torque z")),
    StreamKind.MARKERS: _cols(
        ("marker", "text", "marker name"), *_XYZ_W),
    StreamKind.EVENTS: _cols(
        ("kind", "text", "mode | log | contact | info"),
        ("level", "text", "debug | info | warning | error"),
        ("text", "text", "the message (from the file: data, escape before rendering)")),
    StreamKind.INNOVATIONS: _cols(
        ("x", "m", "position innovation, world x (external vision; GNSS or vision in old logs)"),
        ("y", "m", "position innovation, world y"), ("z", "m", "position innovation, world z"),
        ("vx", "m/s", "velocity innovation, world x"),
        ("vy", "m/s", "velocity innovation, world y"),
        ("vz", "m/s", "velocity innovation, world z"),
        ("yaw", "rad", "heading innovation (the fused yaw source), sign of the trial yaw")),
    StreamKind.INNOVATION_TEST_RATIOS: _cols(
        ("x", "", "position test ratio, world x (innovation^2 / (gate^2 variance); > 1 rejected)"),
        ("y", "", "position test ratio, world y"), ("z", "", "position test ratio, world z"),
        ("vx", "", "velocity test ratio, world x"), ("vy", "", "velocity test ratio, world y"),
        ("vz", "", "velocity test ratio, world z"), ("yaw", "", "heading test ratio")),
    StreamKind.VIBRATION: _cols(
        ("accel", "m/s^2", "accelerometer high-frequency vibration metric (vehicle_imu_status)"),
        ("gyro", "rad/s", "gyro high-frequency vibration metric (vehicle_imu_status)"),
        ("coning", "rad^2", "delta-angle coning metric (vehicle_imu_status; old logs: "
         "estimator_status.vibe[0])"),
        ("dang", "rad", "delta-angle high-frequency vibration (old logs: vibe[1])"),
        ("dvel", "m/s", "delta-velocity high-frequency vibration (old logs: vibe[2])")),
})


def column_names(kind: StreamKind) -> tuple[str, ...]:
    """The column names of ``kind``, in order."""
    return tuple(c.name for c in COLUMNS[kind])


@cache
def column_index(kind: StreamKind) -> pd.Index:
    """The column labels of ``kind`` as one shared, immutable :class:`pandas.Index`.

    Frames built with it share the index and its lookup table: building pandas' string index
    from a list of names and its hash table costs more than a small stream's data (about
    0.2 ms per frame), and :func:`validate_frame` recognises the shared index at once.
    """
    return pd.Index(column_names(kind))


def empty_frame(kind: StreamKind) -> pd.DataFrame:
    """A zero-row frame of ``kind`` with the right columns and dtypes."""
    return make_frame(kind, np.zeros(0))


def make_frame(
    kind: StreamKind,
    t: npt.ArrayLike,
    columns: Mapping[str, npt.ArrayLike] | None = None,
) -> pd.DataFrame:
    """Build a stream frame: ``t`` (s) plus the given columns; absent columns are NaN / "".

    Raises:
        ModelError: a column name is not part of ``kind`` or a length does not match ``t``.
    """
    t_arr = np.asarray(t, dtype=np.float64).ravel()
    given = dict(columns or {})
    allowed = column_names(kind)
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise ModelError(kind.value, f"unknown columns {unknown}; allowed {list(allowed)}")
    cols = COLUMNS[kind]
    arrays: dict[str, npt.NDArray[np.generic]] = {}
    for col in cols[1:]:
        if col.name not in given:
            continue
        arr = np.asarray(given[col.name])
        if arr.ndim == 0:
            arr = np.full(t_arr.shape, arr.item())
        if arr.shape[0] != t_arr.shape[0]:
            raise ModelError(
                f"{kind.value}.{col.name}", f"has {arr.shape[0]} rows, t has {t_arr.shape[0]}"
            )
        arrays[col.name] = arr
    if not any(c.is_text for c in cols):
        # one float64 block, filled in place: no per-column copies or block consolidation
        # (columns, rows) in memory = pandas' own block layout, so the frame wraps it as is
        block = np.full((len(cols), t_arr.shape[0]), np.nan)
        block[0] = t_arr
        for j, col in enumerate(cols[1:], start=1):
            if col.name in arrays:
                block[j] = arrays[col.name]
        return pd.DataFrame(block.T, columns=column_index(kind), copy=False)
    data: dict[str, object] = {"t": t_arr}
    for col in cols[1:]:
        if col.is_text:
            values = arrays.get(col.name, np.full(t_arr.shape, "", dtype=object))
            data[col.name] = pd.Series(np.asarray(values, dtype=object)).astype("string")
        else:
            data[col.name] = (arrays[col.name].astype(np.float64) if col.name in arrays
                              else np.full(t_arr.shape, np.nan))
    return pd.DataFrame(data)


def validate_frame(kind: StreamKind, frame: pd.DataFrame, where: str = "") -> None:
    """Check that ``frame`` has exactly the columns of ``kind`` and a non-decreasing ``t``.

    Raises:
        ModelError: naming ``where`` (a source path or stream name) and what is wrong.
    """
    label = where or kind.value
    expected = column_names(kind)
    if frame.columns is not column_index(kind) and tuple(frame.columns) != expected:
        raise ModelError(label, f"{kind.value} columns {list(frame.columns)} != {list(expected)}")
    check_times(frame["t"].to_numpy(), label)


def check_times(t: npt.NDArray[np.generic], label: str) -> None:
    """The rule for a stream's ``t`` column: float64 seconds, never decreasing.

    Raises:
        ModelError: naming ``label`` and what is wrong.
    """
    if t.dtype != np.float64:
        raise ModelError(label, f"t has dtype {t.dtype}, expected float64 seconds")
    if t.size > 1 and not np.all(np.diff(t) >= 0):
        bad = int(np.count_nonzero(np.diff(t) < 0))
        raise ModelError(label, f"t decreases at {bad} samples")
