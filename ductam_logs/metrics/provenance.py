"""Where each metric came from: the streams, the method and the assumptions it rests on.

:func:`~ductam_logs.metrics.summary.compute_metrics` records one :class:`Provenance` per input
(``tracking``, ``attitude``, ``rpm``, ...); each catalog definition names the input it reads
(``MetricDef.input``) and the vehicle settings it needs besides (``MetricDef.needs``). The
metrics JSON then carries, for every metric that has a value, ``provenance[name] = {"streams",
"source", "window", "assumptions"}``, the assumptions naming every vehicle setting used that
neither the manifest nor the log states (:func:`vehicle_assumptions`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, fields
from typing import Any

from ductam_logs.model.trial import Stream, VehicleParams

__all__ = ["Provenance", "stream_id", "vehicle_assumptions", "vehicle_json"]


@dataclass(frozen=True)
class Provenance:
    """The origin of one input of the metrics.

    Attributes:
        streams: ``source:topic (kind)`` of every stream read.
        source: the method or rule that produced the values (module.function: rule).
        window: the time window the values cover (``[a, b] s``), ``""`` when not windowed.
        assumptions: sentences on what was assumed (besides the vehicle settings).
        vehicle: the vehicle settings (``VehicleParams`` field names) the values depend on.
    """

    streams: tuple[str, ...]
    source: str
    window: str = ""
    assumptions: tuple[str, ...] = ()
    vehicle: tuple[str, ...] = ()


def stream_id(stream: Stream) -> str:
    """``source:topic (kind)`` of a stream."""
    return f"{stream.source}:{stream.topic or stream.kind.value} ({stream.kind.value})"


def vehicle_assumptions(vehicle: VehicleParams, stated: Iterable[str],
                        used: Iterable[str]) -> tuple[str, ...]:
    """One sentence per vehicle setting in ``used`` that is not ``stated``."""
    known = set(stated)
    out = []
    for name in dict.fromkeys(used):
        if name not in known:
            out.append(f"vehicle {name} = {_show(getattr(vehicle, name))} assumed (DuctAM's "
                       "default; the manifest does not state it)")
    return tuple(out)


def _show(value: Any) -> str:
    return "[" + ", ".join(f"{v:g}" for v in value) + "]" if isinstance(value, tuple) \
        else f"{value:g}"


def vehicle_json(vehicle: VehicleParams, stated: Iterable[str]) -> dict[str, Any]:
    """``{"from": "manifest" | "assumed", "stated": [...], "assumed": [...], <field>: value}``:
    ``manifest`` when the manifest states at least the mass; the settings it does not state are
    listed under ``assumed``."""
    known = set(stated)
    names = [f.name for f in fields(VehicleParams)]
    out: dict[str, Any] = {
        "from": "manifest" if "mass_kg" in known else "assumed",
        "stated": [n for n in names if n in known],
        "assumed": [n for n in names if n not in known]}
    for n in names:
        v = getattr(vehicle, n)
        out[n] = list(v) if isinstance(v, tuple) else float(v)
    return out
