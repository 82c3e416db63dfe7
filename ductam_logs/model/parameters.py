"""Flight-controller parameters of a source: values at the start, defaults, changes in flight.

A PX4 ULog holds the parameters at the start of logging (``P`` messages before the data), the
defaults where the logger wrote them (``Q`` messages: the system default and the default of
the current airframe), and ``P`` messages inside the data (a parameter changed during the log,
dated by the last data timestamp before it). Values are what the file holds (int or float);
times are on the trial clock, s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from functools import cached_property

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


@dataclass(frozen=True, init=False, eq=False)
class ParameterSet:
    """The parameters of one source (empty for formats without parameters).

    The start values are held as columns (``names``, ``values``, ``defaults``,
    ``default_from``: one entry per parameter, in the same order); :attr:`parameters` gives
    them as :class:`Parameter` objects, built on first use (a PX4 log holds about a thousand
    and most callers never look at them). Construct it from :class:`Parameter` objects, or
    from the columns with :meth:`from_columns`; both give equal sets.
    """

    source: str
    names: tuple[str, ...]
    values: tuple[int | float, ...]
    defaults: tuple[int | float | None, ...]
    default_from: tuple[str, ...]
    changes: tuple[ParameterChange, ...]

    def __init__(self, source: str, parameters: Sequence[Parameter] = (),
                 changes: Sequence[ParameterChange] = ()) -> None:
        self._set(source, tuple(p.name for p in parameters),
                  tuple(p.value for p in parameters), tuple(p.default for p in parameters),
                  tuple(p.default_from for p in parameters), tuple(changes))

    def _set(self, source: str, names: tuple[str, ...], values: tuple[int | float, ...],
             defaults: tuple[int | float | None, ...], default_from: tuple[str, ...],
             changes: tuple[ParameterChange, ...]) -> None:
        if not len(names) == len(values) == len(defaults) == len(default_from):
            raise ValueError(f"parameter columns of {source!r} differ in length: {len(names)} "
                             f"names, {len(values)} values, {len(defaults)} defaults, "
                             f"{len(default_from)} default origins")
        for name, value in (("source", source), ("names", names), ("values", values),
                            ("defaults", defaults), ("default_from", default_from),
                            ("changes", changes)):
            object.__setattr__(self, name, value)

    @classmethod
    def from_columns(cls, source: str, names: Sequence[str], values: Sequence[int | float],
                     defaults: Sequence[int | float | None], default_from: Sequence[str],
                     changes: Sequence[ParameterChange] = ()) -> ParameterSet:
        """The set whose ``i``-th parameter is ``Parameter(names[i], values[i], defaults[i],
        default_from[i])`` (equal to constructing it from those objects)."""
        out = cls.__new__(cls)
        out._set(source, tuple(names), tuple(values), tuple(defaults), tuple(default_from),
                 tuple(changes))
        return out

    @cached_property
    def parameters(self) -> tuple[Parameter, ...]:
        """The start values as :class:`Parameter` objects, in column order."""
        return tuple(map(Parameter, self.names, self.values, self.defaults, self.default_from))

    def _key(self) -> tuple[object, ...]:
        return (self.source, self.names, self.values, self.defaults, self.default_from,
                self.changes)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ParameterSet):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        return (f"ParameterSet(source={self.source!r}, parameters={self.parameters!r}, "
                f"changes={self.changes!r})")

    def __getstate__(self) -> dict[str, object]:
        """The columns only (the :class:`Parameter` objects are rebuilt when used)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @property
    def count(self) -> int:
        return len(self.names)

    @property
    def has_defaults(self) -> bool:
        return any(d is not None for d in self.defaults)

    def shifted(self, delta_s: float) -> ParameterSet:
        """The same set with ``delta_s`` added to the change times."""
        return ParameterSet.from_columns(
            self.source, self.names, self.values, self.defaults, self.default_from,
            tuple(replace(c, t_s=c.t_s + delta_s) for c in self.changes))

    def get(self, name: str) -> Parameter | None:
        for i, n in enumerate(self.names):
            if n == name:
                return self.parameters[i]
        return None

    def non_default(self) -> tuple[Parameter, ...]:
        """Parameters whose start value differs from the logged default (name order)."""
        return tuple(sorted((p for p in self.parameters if p.non_default), key=lambda p: p.name))

    def changed_in_flight(self) -> tuple[ParameterChange, ...]:
        """Changes logged during the log whose value differs from the value before them
        (time order); a re-write of the same value is not a change."""
        current = dict(zip(self.names, self.values, strict=True))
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
