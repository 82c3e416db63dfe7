"""The metrics layer: trials in, typed results out (never imports sim, reports or cli).

>>> from ductam_logs.metrics import compute_metrics
>>> metrics = compute_metrics(trial)                 # doctest: +SKIP
>>> metrics.to_json_dict()["tracking_rmse_xy_m"]     # doctest: +SKIP

Modules: :mod:`.alignment` (clock offsets, spatial alignment), :mod:`.resample`,
:mod:`.tracking`, :mod:`.attitude`, :mod:`.modes`, :mod:`.contact`, :mod:`.rpm`,
:mod:`.force_rig`, :mod:`.outcomes`, :mod:`.summary` (everything at once), :mod:`.claims` and
:mod:`.check` (the paper's claims as data, and their evaluation).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ductam_logs.metrics.summary import MetricOptions, TrialMetrics

__all__ = ["MetricOptions", "TrialMetrics", "compute_metrics"]


def compute_metrics(trial: Any, window: Any = None, options: Any = None) -> TrialMetrics:
    """See :func:`ductam_logs.metrics.summary.compute_metrics`."""
    from ductam_logs.metrics.summary import compute_metrics as _compute

    return _compute(trial, window, options)


def __getattr__(name: str) -> Any:
    if name in ("MetricOptions", "TrialMetrics"):
        from ductam_logs.metrics import summary

        return getattr(summary, name)
    raise AttributeError(name)
