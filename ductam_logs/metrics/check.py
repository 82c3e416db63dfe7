"""Evaluate the paper's claims (:mod:`.claims`) on observations of trials.

An :class:`Observation` is one trial's metrics JSON (:func:`.catalog.metrics_json`; values are
read through the catalog),
labelled with its scenario, mode, rig variant and seed, plus the experiment's set-up values
(payload masses) where known. :func:`evaluate_claims` gives one :class:`ClaimResult` per claim:

* exact: the formula on the paper's own inputs, rounded to the paper's decimals, equals the
  paper's digits;
* reproduced: the mean over the matching trials (one per seed) lies in the tolerance band; with
  two or more runs the 95 % confidence interval of the mean (Student t) is reported too;
* comparison: the ratio metric(mode) / metric(versus), per seed where seeds pair up, lies in
  the band.

A claim without any matching trial is *not evaluated* (``passed`` None), which is not a failure;
a matching trial whose metric is null fails, with the metric's reason.

A calibrated claim with a ``model_gap`` (claims.toml) evaluated on simulated trials only is a
*known gap* when it fails (the simulator cannot reach that fit: stated, counted, not blocking)
and a *stale gap* when it passes (the record is out of date: blocking). On real trials the
gap does not apply. :attr:`CheckReport.blocking` counts what makes ``check`` fail.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import numpy as np

from ductam_logs.metrics.base import NotApplicable
from ductam_logs.metrics.catalog import number
from ductam_logs.metrics.claims import Claim, ClaimClass, ClaimKind, load_claims
from ductam_logs.metrics.force_rig import relative_difference_percent

__all__ = [
    "CheckReport",
    "ClaimResult",
    "ClassCount",
    "Observation",
    "evaluate_claims",
    "exact_value",
    "observations_from_metrics",
    "rig_variant",
]


@dataclass(frozen=True)
class Observation:
    """One trial's metrics for the check.

    Attributes:
        scenario: the task name (``figure8``, ``force-rig``, ``cart``, ...).
        mode: ``duct`` / ``quad`` / ``mixed``.
        values: the trial's metrics JSON (names as in ``TrialMetrics.to_json_dict``).
        variant: the rig for force-rig trials (``scale`` / ``stand``), else None.
        seed: the simulator seed (None for a real trial).
        setup: set-up values of the experiment (``payload_kg``), where known.
        trial: the trial's name (for messages).
    """

    scenario: str
    mode: str
    values: Mapping[str, Any]
    variant: str | None = None
    seed: int | None = None
    setup: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    trial: str = ""


@dataclass(frozen=True)
class ClaimResult:
    """The verdict on one claim. ``measured`` is the mean over runs (None: nothing measured)."""

    claim: Claim
    measured: float | None
    passed: bool | None
    detail: str
    runs: int = 0
    interval: tuple[float, float] | None = None
    samples: tuple[float, ...] = ()
    gap_applies: bool = False

    @property
    def known_gap(self) -> bool:
        """Failed on simulated trials, as the claim's ``model_gap`` records it will."""
        return self.gap_applies and self.passed is False

    @property
    def stale_gap(self) -> bool:
        """Passed on simulated trials although its ``model_gap`` says it cannot."""
        return self.gap_applies and self.passed is True

    @property
    def band(self) -> tuple[float, float] | None:
        if self.claim.kind is ClaimKind.EXACT:
            return None
        return self.claim.tolerance.band(self.claim.value)

    @property
    def verdict(self) -> str:
        if self.known_gap:
            return "FAIL (known gap)"
        if self.stale_gap:
            return "pass (gap record stale)"
        return {True: "pass", False: "FAIL", None: "not evaluated"}[self.passed]


@dataclass(frozen=True)
class ClassCount:
    """Verdicts of the claims of one class."""

    passed: int = 0
    failed: int = 0
    not_evaluated: int = 0


@dataclass(frozen=True)
class CheckReport:
    """The verdicts in claim order. Only ``predicted`` and ``qualitative`` passes count as the
    paper reproduced (:attr:`reproduced`); ``calibrated`` passes say the fit is up to date,
    ``setup`` ones that the inputs were recorded, ``exact`` ones that the paper's arithmetic
    holds."""

    results: tuple[ClaimResult, ...]

    def by_class(self) -> dict[ClaimClass, ClassCount]:
        """Counts per class, every class present (zeros where none)."""
        out: dict[ClaimClass, ClassCount] = {}
        for cls in ClaimClass:
            rs = [r for r in self.results if r.claim.claim_class is cls]
            out[cls] = ClassCount(sum(r.passed is True for r in rs),
                                  sum(r.passed is False for r in rs),
                                  sum(r.passed is None for r in rs))
        return out

    @property
    def reproduced(self) -> int:
        """Passed predicted and qualitative claims: the results of the paper reproduced."""
        return sum(1 for r in self.results
                   if r.passed is True and r.claim.claim_class.reproduces)

    @property
    def out_of_sample(self) -> int:
        """Evaluated predicted and qualitative claims (the denominator of :attr:`reproduced`)."""
        return sum(1 for r in self.results
                   if r.passed is not None and r.claim.claim_class.reproduces)

    @property
    def passed(self) -> int:
        return sum(1 for r in self.results if r.passed is True)

    @property
    def failed(self) -> int:
        return sum(1 for r in self.results if r.passed is False)

    @property
    def not_evaluated(self) -> int:
        return sum(1 for r in self.results if r.passed is None)

    @property
    def known_gaps(self) -> int:
        """Failures that a claim's ``model_gap`` records (simulated trials): not blocking."""
        return sum(1 for r in self.results if r.known_gap)

    @property
    def stale_gaps(self) -> int:
        """Passes of claims whose ``model_gap`` says they cannot pass: the record is stale."""
        return sum(1 for r in self.results if r.stale_gap)

    @property
    def blocking(self) -> int:
        """What fails the check: failures other than known gaps, plus stale gap records."""
        return self.failed - self.known_gaps + self.stale_gaps

    def to_json_dict(self) -> dict[str, Any]:
        """The check as JSON: claims (id, paper, measured, unit, pass, ...), passed, failed."""
        rows = []
        for r in self.results:
            band = r.band
            rows.append({
                "id": r.claim.id, "section": r.claim.section, "quantity": r.claim.quantity,
                "kind": r.claim.kind.value, "class": r.claim.claim_class.value,
                "parameter": r.claim.parameter, "paper": r.claim.value,
                "measured": _finite(r.measured), "unit": r.claim.unit, "pass": r.passed,
                "tolerance": (None if r.claim.kind is ClaimKind.EXACT
                              else r.claim.tolerance.describe(r.claim.value)),
                "band": None if band is None else [_finite(band[0]), _finite(band[1])],
                "runs": r.runs,
                "interval95": None if r.interval is None else [_finite(v) for v in r.interval],
                "detail": r.detail, "model_gap": r.claim.model_gap,
                "known_gap": r.known_gap, "stale_gap": r.stale_gap,
            })
        classes = {cls.value: {"passed": n.passed, "failed": n.failed,
                               "not_evaluated": n.not_evaluated}
                   for cls, n in self.by_class().items()}
        return {"claims": rows, "passed": self.passed, "failed": self.failed,
                "not_evaluated": self.not_evaluated, "known_gaps": self.known_gaps,
                "stale_gaps": self.stale_gaps, "blocking": self.blocking, "classes": classes,
                "reproduced": self.reproduced, "out_of_sample": self.out_of_sample}


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


# --------------------------------------------------------------------------- exact
def _equivalent_pitch(inputs: Mapping[str, float]) -> float:
    return math.degrees(math.atan2(inputs["force_g"], inputs["mass_g"]))


def _relative_difference(inputs: Mapping[str, float]) -> float:
    return relative_difference_percent(inputs["value"], inputs["reference"])


_FORMULAS: Mapping[str, Callable[[Mapping[str, float]], float]] = MappingProxyType({
    "equivalent_pitch_deg": _equivalent_pitch,
    "relative_difference_percent": _relative_difference,
})


def exact_value(claim: Claim) -> float:
    """The unrounded value of an exact claim's formula on its inputs."""
    if claim.formula is None or claim.formula not in _FORMULAS:
        raise KeyError(f"claim {claim.id!r}: unknown formula {claim.formula!r}; "
                       f"known {sorted(_FORMULAS)}")
    return _FORMULAS[claim.formula](claim.inputs)


def _exact(claim: Claim) -> ClaimResult:
    raw = exact_value(claim)
    d = claim.decimals or 0
    got = f"{raw:.{d}f}"
    want = f"{claim.value:.{d}f}"
    return ClaimResult(claim, float(got), got == want,
                       f"{claim.formula}({dict(claim.inputs)}) = {raw:.6g} -> {got}", 1)


# --------------------------------------------------------------------------- measured
def _stats(values: Sequence[float]) -> tuple[float, tuple[float, float] | None]:
    arr = np.asarray(values, dtype=np.float64)
    mean = float(arr.mean())
    if arr.size < 2:
        return mean, None
    from ductam_logs.metrics.student_t import t_ppf

    half = float(t_ppf(0.975, arr.size - 1) * arr.std(ddof=1) / math.sqrt(arr.size))
    return mean, (mean - half, mean + half)


def _matching(claim: Claim, obs: Iterable[Observation], mode: str | None) -> list[Observation]:
    return [o for o in obs if o.scenario == claim.scenario and o.mode == mode
            and (claim.variant is None or o.variant == claim.variant)]


_UNKNOWN_SETUP = "\x00setup:"


def _value(claim: Claim, o: Observation, everything: Sequence[Observation]) -> float | str:
    """A number, or the reason there is none."""
    metric = claim.metric or ""
    if metric.startswith("setup:"):
        key = metric.split(":", 1)[1]
        if key not in o.setup:
            return _UNKNOWN_SETUP + f"{o.trial}: set-up value {key!r} unknown for this trial"
        return float(o.setup[key]) * claim.factor
    if metric == "derived:rig_difference_percent":
        return _rig_difference(o, everything)
    raw = number(o.values, metric)
    if isinstance(raw, NotApplicable):
        return f"{o.trial}: {metric} is null ({raw.reason})"
    v = raw * claim.factor
    return abs(v) if claim.absolute else v


def _rig_difference(o: Observation, everything: Sequence[Observation]) -> float | str:
    """|scale push - stand push| / stand push, %, for the scale and stand runs of one seed."""
    if o.variant != "scale":
        return "not a scale trial"
    stands = [s for s in everything if s.scenario == o.scenario and s.variant == "stand"
              and s.mode == o.mode and (o.seed is None or s.seed == o.seed)]
    if not stands:
        return f"{o.trial}: no stand trial to compare with"
    a = number(o.values, "max_push_force_g")
    b = number(stands[0].values, "max_push_force_g")
    if isinstance(a, NotApplicable) or isinstance(b, NotApplicable) or b == 0:
        return f"{o.trial}: max_push_force_g is null or zero"
    return relative_difference_percent(a, b)


def _reproduced(claim: Claim, obs: Sequence[Observation]) -> ClaimResult:
    pool = _matching(claim, obs, claim.mode)
    if claim.metric == "derived:rig_difference_percent":
        pool = [o for o in obs if o.scenario == claim.scenario and o.mode == claim.mode
                and o.variant == "scale"]
    if not pool:
        return ClaimResult(claim, None, None,
                           f"no trial of {claim.scenario}/{claim.mode}"
                           + (f"/{claim.variant}" if claim.variant else ""))
    values: list[float] = []
    problems: list[str] = []
    for o in pool:
        v = _value(claim, o, obs)
        if isinstance(v, str):
            problems.append(v)
        else:
            values.append(v)
    if problems and all(p.startswith(_UNKNOWN_SETUP) for p in problems):
        # a set-up value nobody recorded is not a failed reproduction
        return ClaimResult(claim, None, None, problems[0][len(_UNKNOWN_SETUP):], len(pool))
    if problems:
        return ClaimResult(claim, None, False,
                           "; ".join(p.removeprefix(_UNKNOWN_SETUP) for p in problems[:3]),
                           len(pool))
    mean, ci = _stats(values)
    lo, hi = claim.tolerance.band(claim.value)
    ok = lo <= mean <= hi
    detail = f"mean of {len(values)} run(s)" + ("" if ok else
                                                f" outside [{lo:g}, {hi:g}] {claim.unit}")
    return ClaimResult(claim, mean, ok, detail, len(values), ci, tuple(values))


def _comparison(claim: Claim, obs: Sequence[Observation]) -> ClaimResult:
    left, right = _matching(claim, obs, claim.mode), _matching(claim, obs, claim.versus)
    if not left or not right:
        return ClaimResult(claim, None, None, f"needs trials of {claim.scenario} in both "
                           f"{claim.mode} and {claim.versus} mode")
    lv = [(o.seed, _value(claim, o, obs)) for o in left]
    rv = [(o.seed, _value(claim, o, obs)) for o in right]
    bad = [v for _, v in (*lv, *rv) if isinstance(v, str)]
    if bad:
        return ClaimResult(claim, None, False, "; ".join(str(b) for b in bad[:3]), len(left))
    rmap = {s: float(v) for s, v in rv}
    paired = [float(v) / rmap[s] for s, v in lv if s is not None and s in rmap and rmap[s] != 0]
    if paired:
        ratios = paired
        how = f"per-seed ratio over {len(paired)} seed(s)"
    else:
        denom = float(np.mean([float(v) for _, v in rv]))
        if denom == 0:
            return ClaimResult(claim, None, False, f"{claim.versus}-mode {claim.metric} is 0")
        ratios = [float(np.mean([float(v) for _, v in lv])) / denom]
        how = "ratio of the means"
    mean, ci = _stats(ratios)
    lo, hi = claim.tolerance.band(claim.value)
    ok = lo <= mean <= hi
    return ClaimResult(claim, mean, ok, f"{claim.metric} {claim.mode}/{claim.versus}: {how}",
                       len(ratios), ci, tuple(ratios))


def evaluate_claims(
    observations: Sequence[Observation], claims: Sequence[Claim] | None = None
) -> CheckReport:
    """Verdicts on ``claims`` (default: all of ``claims.toml``) given the observations."""
    out = []
    for c in claims if claims is not None else load_claims():
        if c.kind is ClaimKind.EXACT:
            r = _exact(c)
        elif c.kind is ClaimKind.REPRODUCED:
            r = _reproduced(c, observations)
        else:
            r = _comparison(c, observations)
        if c.model_gap is not None and _simulated_only(c, observations):
            r = replace(r, gap_applies=True)
        out.append(r)
    return CheckReport(tuple(out))


def _simulated_only(claim: Claim, obs: Sequence[Observation]) -> bool:
    """True when every trial the claim is measured on is simulated (has a seed)."""
    pool = [o for o in obs if o.scenario == claim.scenario
            and o.mode in (claim.mode, claim.versus)
            and (claim.variant is None or o.variant == claim.variant)]
    return bool(pool) and all(o.seed is not None for o in pool)


def rig_variant(source: str) -> str | None:
    """``scale`` / ``stand`` when a rig source or topic name says so, else None."""
    low = source.lower()
    for name in ("scale", "stand"):
        if name in low:
            return name
    return None


def observations_from_metrics(
    values: Mapping[str, Any],
    scenario: str,
    mode: str,
    *,
    seed: int | None = None,
    setup: Mapping[str, float] | None = None,
    trial: str = "",
    variant: str | None = None,
) -> tuple[Observation, ...]:
    """Observations of one trial's metrics JSON.

    Force-rig trials are labelled with their rig: ``variant`` when given, else the rig named by
    a force source (:func:`rig_variant`), else by the trial's name, else ``stand`` (it measures
    both ways; a scale says so in its name). A trial whose force sources name *different* rigs
    gives one observation per rig, with that rig's maxima (the same rig logged twice, as a CSV
    and a bag topic, stays one observation).
    """
    base = dict(values)
    su = MappingProxyType(dict(setup or {}))
    rigs = list(base.get("rigs") or [])
    default = variant or rig_variant(trial) or ("stand" if scenario == "force-rig" else None)
    groups: dict[str | None, list[Mapping[str, Any]]] = {}
    for rig in rigs:
        groups.setdefault(variant or rig_variant(str(rig["source"])) or default, []).append(rig)
    if len(groups) <= 1:
        label = next(iter(groups)) if groups else default
        return (Observation(scenario, mode, MappingProxyType(base), label, seed, su, trial),)
    out = []
    for label, members in groups.items():
        push = max(members, key=lambda r: float(r["max_push_force_g"]))
        pull = max(members, key=lambda r: float(r["max_pull_force_g"]))
        v = dict(base)
        v["max_push_force_g"] = push["max_push_force_g"]
        v["max_pull_force_g"] = pull["max_pull_force_g"]
        v["equivalent_pitch_push_deg"] = push.get("equivalent_pitch_push_deg")
        v["equivalent_pitch_pull_deg"] = pull.get("equivalent_pitch_pull_deg")
        out.append(Observation(scenario, mode, MappingProxyType(v), label, seed, su,
                               f"{trial}[{label}]"))
    return tuple(out)
