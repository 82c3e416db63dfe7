"""Signal helpers of the calibration fits: first-order filters on uniform grids, stream lookup."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.signal import lfilter

from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import Stream, Trial

__all__ = ["fcu_stream", "first_order", "label", "uniform_grid"]

FloatArray = npt.NDArray[np.float64]


def uniform_grid(t0: float, t1: float, dt: float) -> FloatArray:
    """``t0, t0 + dt, ...`` up to ``t1`` (s)."""
    n = max(2, math.floor((t1 - t0) / dt) + 1)
    return t0 + dt * np.arange(n, dtype=np.float64)


def first_order(x: FloatArray, dt: float, tau: float) -> FloatArray:
    """Response of ``y' = (x - y) / tau`` (tau s) to ``x`` held over each ``dt`` step, exact
    discretization, starting at rest at ``x[0]``; ``tau <= 0`` returns ``x``."""
    if tau <= 0:
        return x.copy()
    a = 1.0 - math.exp(-dt / tau)
    out, _ = lfilter([a], [1.0, a - 1.0], x, zi=[(1.0 - a) * x[0]])
    return np.asarray(out, dtype=np.float64)


def fcu_stream(trial: Trial, kind: StreamKind, topic: str = "") -> Stream | None:
    """The flight controller's stream of ``kind`` for the vehicle: from a ``ulog`` source when
    there is one (preferring ``topic``), else the first vehicle stream of that kind."""
    body = trial.meta.vehicle_body
    streams = [s for s in trial.find(kind, body) if s.samples]
    ulog_ids = {src.id for src in trial.sources if src.format == "ulog"}
    ranked = sorted(streams, key=lambda s: (s.source not in ulog_ids, s.topic != topic))
    return ranked[0] if ranked else None


def label(trial: Trial, stream: Stream) -> str:
    """``"TRIAL: SOURCE_PATH topic"`` for the provenance of a value."""
    path = next((s.path for s in trial.sources if s.id == stream.source), stream.source)
    return f"{trial.meta.name}: {path} {stream.topic or stream.kind.value}".rstrip()
