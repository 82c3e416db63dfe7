"""ULog actuator commands and motor speeds.

Which outputs / ESCs drive the rotors T1..T4 and the ducted fans T5, T6 is a vehicle setting
(:class:`~ductam_logs.model.trial.VehicleParams` ``rotor_channels`` / ``duct_channels``, 1-based).

* ``actuator_outputs.output[]`` is PWM (us): rotors ``(pwm - pwm_min) / (pwm_max - pwm_min)``
  (0..1), ducts ``(pwm - duct_pwm_center) / (pwm_max - duct_pwm_center)`` (-1..1, negative =
  reversed). Not clipped: PX4's disarmed value (e.g. 900 us) shows as slightly negative.
  Channels at or beyond ``noutputs`` are NaN.
* ``actuator_motors.control[]`` is already normalized (-1..1; NaN = disarmed).
* ``esc_status.esc[N].esc_rpm``: N comes from the log's format (8 in older logs, 12 now); only
  the first ``esc_count`` entries of a message are valid. Duct speeds keep their sign.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import IssueKind
from ductam_logs.parsers.ulog.topics import Built, TopicTable, ULogContext

__all__ = ["build_actuator_motors", "build_actuator_outputs", "build_rpm", "esc_array_size"]

FloatArray = npt.NDArray[np.float64]


def _channels(ctx: ULogContext) -> tuple[tuple[int, bool], ...]:
    """(1-based channel, is_duct) for the six actuator columns u1..u6 / rpm1..rpm6."""
    v = ctx.vehicle
    return tuple((c, v.is_duct(i)) for i, c in enumerate(v.actuator_channels, start=1))


def _array_size(table: TopicTable, base: str, leaf: str = "") -> int:
    if base in table.field_counts:
        return table.field_counts[base]
    n = 0
    while table.has(f"{base}[{n}]{leaf}"):
        n += 1
    return n


def esc_array_size(table: TopicTable) -> int:
    """N of ``esc_report[N] esc`` in this log's ``esc_status`` format."""
    return _array_size(table, "esc", ".esc_rpm")


def _missing_channels(ctx: ULogContext, table: TopicTable, size: int, what: str,
                      kind: StreamKind) -> Built:
    beyond = [c for c, _ in _channels(ctx) if not 1 <= c <= size]
    if not beyond:
        return Built()
    return Built.of_issue(ctx.issue(
        IssueKind.MISSING, f"{table.topic}: channels {beyond} are beyond the {size} {what} "
        "in this log (columns NaN)", kind.value))


def build_actuator_outputs(ctx: ULogContext, table: TopicTable) -> Built:
    """``actuator_outputs`` PWM to normalized commands u1..u6."""
    size = _array_size(table, "output")
    v = ctx.vehicle
    n_out = (table.raw("noutputs").astype(np.int64) if table.has("noutputs")
             else np.full(len(table), size))
    cols: dict[str, FloatArray] = {}
    for i, (ch, _) in enumerate(_channels(ctx), start=1):
        if not 1 <= ch <= size:
            continue
        pwm = table.col(f"output[{ch - 1}]")
        pwm[n_out < ch] = np.nan
        cols[f"u{i}"] = v.command_from_pwm(pwm, i)
    built = ctx.stream(StreamKind.ACTUATORS, table.topic, table.timestamps_us(), cols)
    return built + _missing_channels(ctx, table, size, "outputs", StreamKind.ACTUATORS)


def build_actuator_motors(ctx: ULogContext, table: TopicTable) -> Built:
    """``actuator_motors.control[]`` (already normalized) to u1..u6."""
    size = _array_size(table, "control")
    cols = {f"u{i}": table.col(f"control[{ch - 1}]")
            for i, (ch, _) in enumerate(_channels(ctx), start=1) if 1 <= ch <= size}
    built = ctx.stream(StreamKind.ACTUATORS, table.topic, table.timestamps_us(), cols)
    return built + _missing_channels(ctx, table, size, "motors", StreamKind.ACTUATORS)


def build_rpm(ctx: ULogContext, table: TopicTable) -> Built:
    """``esc_status`` to rpm1..rpm6, or no stream and a NO_DATA issue when the log holds no
    speed (``esc_count`` 0 everywhere, or every valid rpm zero)."""
    size = esc_array_size(table)
    n = len(table)
    count = (table.raw("esc_count").astype(np.int64) if table.has("esc_count")
             else np.full(n, size))
    rpm = np.full((n, size), np.nan)
    for j in range(size):
        col = table.col(f"esc[{j}].esc_rpm")
        col[count <= j] = np.nan
        rpm[:, j] = col
    valid = np.isfinite(rpm)
    kind = StreamKind.RPM.value
    if not valid.any():
        return Built.of_issue(ctx.issue(
            IssueKind.NO_DATA, f"{table.topic}: esc_count is 0 in all {n} messages: no RPM data",
            kind, n))
    if not np.any(rpm[valid] != 0):
        return Built.of_issue(ctx.issue(
            IssueKind.NO_DATA, f"{table.topic}: every rpm of the {int(count.max())} ESCs is 0 "
            f"in all {n} messages: no RPM data", kind, n))
    cols: dict[str, FloatArray] = {}
    notes: list[Built] = [_missing_channels(ctx, table, size, "ESCs", StreamKind.RPM)]
    for i, (ch, _) in enumerate(_channels(ctx), start=1):
        if not 1 <= ch <= size:
            continue
        col = rpm[:, ch - 1]
        cols[f"rpm{i}"] = col
        ok = np.isfinite(col)
        if not ok.any():
            notes.append(Built.of_issue(ctx.issue(
                IssueKind.NO_DATA, f"{table.topic}: ESC {ch} (rpm{i}) is beyond esc_count "
                f"(at most {int(count.max())}) in every message (column NaN)", kind)))
        elif i <= 4 and not np.any(col[ok] != 0):  # ducts: parser.duct_idle (commanded?)
            notes.append(Built.of_issue(ctx.issue(
                IssueKind.NO_DATA, f"{table.topic}: ESC {ch} (rpm{i}) reads 0 in every "
                "message", kind, int(ok.sum()))))
    built = ctx.stream(StreamKind.RPM, table.topic, table.timestamps_us(), cols)
    for note in notes:
        built = built + note
    return built
