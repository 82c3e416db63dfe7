"""The metrics layer: trials in, typed results out (never imports sim, reports or cli).

>>> from ductam_logs.metrics import compute_metrics
>>> metrics = compute_metrics(trial)                 # doctest: +SKIP
>>> metrics.to_json_dict()["tracking_rmse_xy_m"]     # doctest: +SKIP

Modules: :mod:`.alignment` (clock offsets, spatial alignment), :mod:`.resample`,
:mod:`.tracking`, :mod:`.attitude`, :mod:`.modes`, :mod:`.contact`, :mod:`.rpm`,
:mod:`.force_rig`, :mod:`.outcomes`, :mod:`.summary` (everything at once), :mod:`.catalog`
(one definition per metric: the contract above this layer), :mod:`.claims` and :mod:`.check`
(the paper's claims as data, and their evaluation).
"""

from __future__ import annotations

from ductam_logs.metrics.summary import MetricOptions, TrialMetrics, compute_metrics

__all__ = ["MetricOptions", "TrialMetrics", "compute_metrics"]
