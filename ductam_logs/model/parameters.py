"""Flight-controller parameters of a source: values at the start, defaults, changes in flight.

A PX4 ULog holds the parameters at the start of logging (``P`` messages before the data), the
defaults where the logger wrote them (``Q`` messages: the system default and the default of
the current airframe), and ``P`` messages inside the data (a parameter changed during the log,
dated by the last data timestamp before it). Values are what the file holds (int or float);
times are on the trial clock, s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

__all__ = ["Parameter", "ParameterChange", "ParameterSet", "parameters_of"]


@dataclass(frozen=True)
class Parameter:
    """One parameter at the start of the log.

    Attributes:
        name: e.g. ``"MPC_XY_VEL_MAX"``.
        value: the value logged at the start.
        default: the default the log states (airframe default first, else the system
            default), or None when the log has no default for it.
        default_from: ``"airframe"``, ``"system"`` or ``""`` (no default logged).
    """

    name: str
    value: int | float
    default: int | float | None = None
    default_from: str = ""

    @property
    def non_default(self) -> bool:
        """True when a default is logged and the value differs from it."""
        return self.default is not None and self.value != self.default


@dataclass(frozen=True)
class ParameterChange:
    """A parameter set to ``value`` at ``t_s`` (trial clock, s) during the log; ``t_s`` is NaN
    when the log does not date it reliably."""

    name: str
    t_s: float
    value: int | float


@dataclass(frozen=True)
class ParameterSet:
    """The parameters of one source (empty for formats without parameters)."""

    source: str
    parameters: tuple[Parameter, ...] = ()
    changes: tuple[ParameterChange, ...] = ()

    @property
    def count(self) -> int:
        return len(self.parameters)

    @property
    def has_defaults(self) -> bool:
        return any(p.default is not None for p in self.parameters)

    def shifted(self, delta_s: float) -> ParameterSet:
        """The same set with ``delta_s`` added to the change times."""
        return replace(self, changes=tuple(replace(c, t_s=c.t_s + delta_s)
                                           for c in self.changes))

    def get(self, name: str) -> Parameter | None:
        for p in self.parameters:
            if p.name == name:
                return p
        return None

    def non_default(self) -> tuple[Parameter, ...]:
        """Parameters whose start value differs from the logged default (name order)."""
        return tuple(sorted((p for p in self.parameters if p.non_default), key=lambda p: p.name))

    def changed_in_flight(self) -> tuple[ParameterChange, ...]:
        """Changes logged during the log whose value differs from the value before them
        (time order); a re-write of the same value is not a change."""
        current = {p.name: p.value for p in self.parameters}
        out = []
        for c in self.changes:  # in log order (a NaN time sorts nowhere)
            if current.get(c.name) != c.value:
                out.append(c)
            current[c.name] = c.value
        return tuple(out)


def parameters_of(sets: Sequence[ParameterSet], source: str) -> ParameterSet:
    """The set of ``source`` among ``sets`` (an empty one when the source has none)."""
    for s in sets:
        if s.source == source:
            return s
    return ParameterSet(source)
