"""PX4 parameters of a ULog (the initial ``P`` messages, ``Q`` defaults, changes in flight).

Defaults come from the logger's ``Q`` messages when the log has them: bit 1 (default of the
current airframe) is preferred to bit 0 (system default). A change is dated by the reader with the
largest data timestamp before the ``P`` message; after a sample with an impossible time (see
:mod:`~ductam_logs.parsers.ulog.timecheck`) that date is meaningless, and the change is kept
with ``t_s`` NaN (time unknown).
"""

from __future__ import annotations

import numpy as np

from ductam_logs.model.parameters import ParameterChange, ParameterSet
from ductam_logs.parsers.ulog.records import ULogFile, Value
from ductam_logs.parsers.ulog.topics import ULogContext

__all__ = ["build_parameters", "unreadable_count"]

_AIRFRAME_BIT = 1
_SYSTEM_BIT = 0


def _value(v: Value) -> int | float:
    """A parameter value as a number; NaN when the log holds no number (damaged bytes): the
    parameter is kept and counted by :func:`unreadable_count`."""
    if type(v) is float or type(v) is int:  # what the reader gives: taken as they are
        return v
    if isinstance(v, int | np.integer):
        return int(v)
    try:
        return float(v)  # bool, or text / bytes of a damaged message
    except (TypeError, ValueError):
        return float("nan")


def _is_nan(v: int | float) -> bool:
    return isinstance(v, float) and v != v


def unreadable_count(parameters: ParameterSet) -> int:
    """How many parameters or changes hold no readable number (kept as NaN)."""
    return (sum(1 for v in parameters.values if _is_nan(v))
            + sum(1 for c in parameters.changes if _is_nan(c.value)))


def build_parameters(ctx: ULogContext, log: ULogFile) -> ParameterSet:
    """The parameters of a read log, in name order (held as columns:
    :class:`~ductam_logs.model.parameters.Parameter` objects are built when asked for)."""
    airframe = log.default_parameters.get(_AIRFRAME_BIT, {})
    system = log.default_parameters.get(_SYSTEM_BIT, {})
    initial = log.initial_parameters
    names = sorted(initial)
    defaults: list[int | float | None] = []
    origins: list[str] = []
    for name in names:
        if name in airframe:
            defaults.append(_value(airframe[name]))
            origins.append("airframe")
        elif name in system:
            defaults.append(_value(system[name]))
            origins.append("system")
        else:
            defaults.append(None)
            origins.append("")
    changes = [ParameterChange(str(c.name), ctx.trial_time_or_nan(float(c.timestamp)),
                               _value(c.value))
               for c in log.changed_parameters]
    return ParameterSet.from_columns(ctx.source, [str(n) for n in names],
                                     [_value(initial[n]) for n in names], defaults, origins,
                                     changes)
