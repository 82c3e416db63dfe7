"""The paper's claims, loaded from ``claims.toml`` (data, not code). See that file's header for
the kinds (exact / reproduced / comparison), the classes (exact / setup / calibrated / predicted /
qualitative: what a pass means) and the tolerance forms.

A band around a value is built from stated uncertainties (``paper`` and ``model``, one standard
deviation each, in the claim's unit): ``value +- k sqrt(paper^2 + model^2)`` with coverage
``k`` (default 2, about 95 %). One-sided bounds (``min`` / ``max``) are for orderings and
outcomes (qualitative claims).
"""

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

__all__ = ["Claim", "ClaimClass", "ClaimKind", "Tolerance", "load_claims"]


class ClaimKind(StrEnum):
    EXACT = "exact"
    REPRODUCED = "reproduced"
    COMPARISON = "comparison"


class ClaimClass(StrEnum):
    """What a pass of the claim means.

    * ``exact``: the paper's own arithmetic, recomputed from its measurements;
    * ``setup``: an input of the experiment echoed (a payload mass in trial.toml);
    * ``calibrated``: a model parameter was set from this number (``parameter`` names it), so a
      pass says the calibration is up to date, not that the model reproduces the paper;
    * ``predicted``: a number the model was not fitted to, judged out of sample;
    * ``qualitative``: an ordering or an outcome (duct below quad, the quad fails).

    Only ``predicted`` and ``qualitative`` passes count as results of the paper reproduced.
    A calibrated claim may carry a ``model_gap``: the fit the simulator cannot reach, with the
    reason (:mod:`.check` reports its failure as a known gap, not as a stale fit).
    """

    EXACT = "exact"
    SETUP = "setup"
    CALIBRATED = "calibrated"
    PREDICTED = "predicted"
    QUALITATIVE = "qualitative"

    @property
    def reproduces(self) -> bool:
        """True for the classes whose passes count as the paper reproduced."""
        return self in (ClaimClass.PREDICTED, ClaimClass.QUALITATIVE)


@dataclass(frozen=True)
class Tolerance:
    """A band around (or bound on) a value.

    Attributes:
        paper / model: one-standard-deviation uncertainties of the paper's value (its set-up:
            resolution, accuracy, a single trial) and of the model's mean (Monte-Carlo spread),
            in the claim's unit; the band is ``value +- k hypot(paper, model)``.
        k: coverage factor of that band (2: about 95 %).
        abs / rel: a fixed half-width (absolute, or relative to the value).
        min / max: explicit one- or two-sided bounds (override the band's ends).
    """

    abs: float | None = None
    rel: float | None = None
    min: float | None = None
    max: float | None = None
    paper: float | None = None
    model: float | None = None
    k: float = 2.0

    @property
    def sigma(self) -> float | None:
        """The combined standard uncertainty hypot(paper, model), or None without either."""
        if self.paper is None and self.model is None:
            return None
        return math.hypot(self.paper or 0.0, self.model or 0.0)

    def band(self, value: float) -> tuple[float, float]:
        """(low, high) for a claim of ``value``; infinite where open."""
        lo, hi = -math.inf, math.inf
        sigma = self.sigma
        if sigma is not None:
            lo, hi = value - self.k * sigma, value + self.k * sigma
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
        sigma = self.sigma
        if sigma is not None and self.min is None and self.max is None:
            return (f"+-{self.k * sigma:.3g} ({self.k:g} x hypot(paper {self.paper or 0:g}, "
                    f"model {self.model or 0:g}))")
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
    claim_class: ClaimClass = ClaimClass.PREDICTED
    parameter: str | None = None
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
    model_gap: str | None = None


_REQUIRED = {
    ClaimKind.EXACT: ("formula", "inputs", "decimals"),
    ClaimKind.REPRODUCED: ("scenario", "mode", "metric", "tolerance"),
    ClaimKind.COMPARISON: ("scenario", "mode", "versus", "metric", "tolerance"),
}
_ALLOWED = ({f for f in Claim.__dataclass_fields__} - {"claim_class"}) | {"class"}
_TOLERANCE_KEYS = frozenset({"abs", "rel", "min", "max", "paper", "model", "k"})


def _class_of(entry: Mapping[str, Any], kind: ClaimKind, cid: str, where: str) -> ClaimClass:
    """The claim's ``class``, checked against its kind, metric and ``parameter``."""
    try:
        cls = ClaimClass(entry["class"])
    except (KeyError, ValueError) as err:
        raise MetricsError(where, f"claim {cid!r}: class must be one of "
                           f"{[c.value for c in ClaimClass]}, got {entry.get('class')!r}"
                           ) from err
    if (cls is ClaimClass.EXACT) != (kind is ClaimKind.EXACT):
        raise MetricsError(where, f"claim {cid!r}: class 'exact' goes with kind 'exact' "
                           f"(and only with it), got class {cls.value!r} kind {kind.value!r}")
    is_setup = str(entry.get("metric", "")).startswith("setup:")
    if (cls is ClaimClass.SETUP) != is_setup:
        raise MetricsError(where, f"claim {cid!r}: class 'setup' goes with a 'setup:' metric "
                           f"(and only with it), got class {cls.value!r} metric "
                           f"{entry.get('metric')!r}")
    if (cls is ClaimClass.CALIBRATED) != bool(entry.get("parameter")):
        raise MetricsError(where, f"claim {cid!r}: a calibrated claim names the model "
                           f"'parameter' it set (and only a calibrated one), got class "
                           f"{cls.value!r} parameter {entry.get('parameter')!r}")
    return cls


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
    cls = _class_of(entry, kind, cid, where)
    gap = entry.get("model_gap")
    if gap is not None and (cls is not ClaimClass.CALIBRATED or not str(gap).strip()):
        raise MetricsError(where, f"claim {cid!r}: 'model_gap' (a fit the simulator cannot "
                           f"reach, stated) is for calibrated claims only and must say why, "
                           f"got class {cls.value!r} model_gap {gap!r}")
    tol = entry.get("tolerance", {})
    bad = sorted(set(tol) - _TOLERANCE_KEYS)
    if bad:
        raise MetricsError(where, f"claim {cid!r}: unknown tolerance keys {bad}")
    return Claim(
        id=cid, section=str(entry["section"]), quantity=str(entry["quantity"]),
        value=float(entry["value"]), unit=str(entry["unit"]), kind=kind,
        reason=str(entry["reason"]), claim_class=cls, parameter=entry.get("parameter"),
        scenario=entry.get("scenario"), mode=entry.get("mode"),
        variant=entry.get("variant"), versus=entry.get("versus"), metric=entry.get("metric"),
        factor=float(entry.get("factor", 1.0)), absolute=bool(entry.get("absolute", False)),
        tolerance=Tolerance(**{k: float(v) for k, v in tol.items()}),
        formula=entry.get("formula"),
        inputs=MappingProxyType({k: float(v) for k, v in entry.get("inputs", {}).items()}),
        decimals=None if entry.get("decimals") is None else int(entry["decimals"]),
        model_gap=None if gap is None else str(gap),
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
