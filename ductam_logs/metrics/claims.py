"""The paper's claims, loaded from ``claims.toml`` (data, not code). See that file's header for
the kinds (exact / reproduced / comparison) and the tolerance forms."""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ductam_logs.errors import MetricsError
from ductam_logs.metrics.catalog import Kind, by_name

__all__ = ["Claim", "ClaimKind", "Tolerance", "load_claims"]


class ClaimKind(StrEnum):
    EXACT = "exact"
    REPRODUCED = "reproduced"
    COMPARISON = "comparison"


@dataclass(frozen=True)
class Tolerance:
    """A band around (or bound on) a value: ``abs``, ``rel`` or explicit ``min`` / ``max``."""

    abs: float | None = None
    rel: float | None = None
    min: float | None = None
    max: float | None = None

    def band(self, value: float) -> tuple[float, float]:
        """(low, high) for a claim of ``value``; infinite where open."""
        lo, hi = -math.inf, math.inf
        if self.abs is not None:
            lo, hi = value - self.abs, value + self.abs
        if self.rel is not None:
            d = abs(value) * self.rel
            lo, hi = value - d, value + d
        if self.min is not None:
            lo = self.min
        if self.max is not None:
            hi = self.max
        return lo, hi

    def describe(self, value: float) -> str:
        if self.abs is not None:
            return f"+-{self.abs:g}"
        if self.rel is not None:
            return f"+-{self.rel * 100:g} %"
        lo, hi = self.band(value)
        if math.isinf(hi):
            return f">= {lo:g}"
        if math.isinf(lo):
            return f"<= {hi:g}"
        return f"[{lo:g}, {hi:g}]"


@dataclass(frozen=True)
class Claim:
    """One claim of the paper (fields as in ``claims.toml``)."""

    id: str
    section: str
    quantity: str
    value: float
    unit: str
    kind: ClaimKind
    reason: str
    scenario: str | None = None
    mode: str | None = None
    variant: str | None = None
    versus: str | None = None
    metric: str | None = None
    factor: float = 1.0
    absolute: bool = False
    tolerance: Tolerance = field(default_factory=Tolerance)
    formula: str | None = None
    inputs: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    decimals: int | None = None


_REQUIRED = {
    ClaimKind.EXACT: ("formula", "inputs", "decimals"),
    ClaimKind.REPRODUCED: ("scenario", "mode", "metric", "tolerance"),
    ClaimKind.COMPARISON: ("scenario", "mode", "versus", "metric", "tolerance"),
}
_ALLOWED = {f for f in Claim.__dataclass_fields__}


#: Metrics a claim may name besides the catalog's numbers (``setup:NAME`` is any set-up value).
_DERIVED = frozenset({"derived:rig_difference_percent"})


def _check_metric(name: object, cid: str, where: str) -> None:
    """A claim's ``metric`` must be a numeric catalog metric, ``setup:NAME`` or a derived one."""
    if name is None or (isinstance(name, str) and (name.startswith("setup:")
                                                   or name in _DERIVED)):
        return
    d = by_name().get(str(name))
    if d is None or d.kind not in (Kind.NUMBER, Kind.COUNT):
        what = "unknown metric" if d is None else f"{d.kind.value} metric (not a number)"
        raise MetricsError(where, f"claim {cid!r}: {what} {name!r}; see the metric catalog "
                           "(docs/metrics.md)")


def _claim(entry: Mapping[str, Any], where: str) -> Claim:
    cid = str(entry.get("id", "?"))
    unknown = sorted(set(entry) - _ALLOWED)
    if unknown:
        raise MetricsError(where, f"claim {cid!r}: unknown keys {unknown}")
    try:
        kind = ClaimKind(entry["kind"])
    except (KeyError, ValueError) as err:
        raise MetricsError(where, f"claim {cid!r}: kind must be one of "
                           f"{[k.value for k in ClaimKind]}") from err
    missing = [k for k in ("id", "section", "quantity", "value", "unit", "reason",
                           *_REQUIRED[kind]) if k not in entry]
    if missing:
        raise MetricsError(where, f"claim {cid!r}: missing {missing}")
    _check_metric(entry.get("metric"), cid, where)
    tol = entry.get("tolerance", {})
    bad = sorted(set(tol) - {"abs", "rel", "min", "max"})
    if bad:
        raise MetricsError(where, f"claim {cid!r}: unknown tolerance keys {bad}")
    return Claim(
        id=cid, section=str(entry["section"]), quantity=str(entry["quantity"]),
        value=float(entry["value"]), unit=str(entry["unit"]), kind=kind,
        reason=str(entry["reason"]), scenario=entry.get("scenario"), mode=entry.get("mode"),
        variant=entry.get("variant"), versus=entry.get("versus"), metric=entry.get("metric"),
        factor=float(entry.get("factor", 1.0)), absolute=bool(entry.get("absolute", False)),
        tolerance=Tolerance(**{k: float(v) for k, v in tol.items()}),
        formula=entry.get("formula"),
        inputs=MappingProxyType({k: float(v) for k, v in entry.get("inputs", {}).items()}),
        decimals=None if entry.get("decimals") is None else int(entry["decimals"]),
    )


def load_claims(path: str | Path | None = None) -> tuple[Claim, ...]:
    """The claims of ``path`` (default: the packaged ``claims.toml``), in file order.

    Raises:
        MetricsError: unreadable file, unknown keys, missing fields, duplicate ids.
    """
    try:
        if path is None:
            text = resources.files("ductam_logs.metrics").joinpath("claims.toml").read_text(
                encoding="utf-8")
            where = "ductam_logs/metrics/claims.toml"
        else:
            text = Path(path).read_text(encoding="utf-8")
            where = str(path)
        doc = tomllib.loads(text)
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise MetricsError(str(path or "claims.toml"), f"cannot read claims: {err}") from err
    claims = tuple(_claim(e, where) for e in doc.get("claim", []))
    seen: set[str] = set()
    for c in claims:
        if c.id in seen:
            raise MetricsError(where, f"duplicate claim id {c.id!r}")
        seen.add(c.id)
    return claims
