"""The normalized trial as one MCAP file with Foxglove schemas: ``DIR/<trial>.mcap``.

Written with the Foxglove SDK (optional extra ``foxglove``), in its own
:class:`foxglove.Context` (no global channels). Every message's log time and ``timestamp`` are
the trial clock in ns plus ``time_origin_ns`` (0 unless the trial has negative times: then the
earliest time maps to 0; the metadata record says so). Topics:

* ``/<body>/pose`` (``foxglove.PoseInFrame``, ``frame_id`` ``world``) and ``/<body>/transform``
  (``foxglove.FrameTransform``, parent ``world``, child ``<body>``) for every body with a
  position stream, and ``/reference/pose``: the poses of :mod:`ductam_logs.export.poses`
  (quaternion fields x, y, z, w of the body-to-world rotation, world z up, m);
* ``/<body>/<kind>/<source>`` (JSON, with a JSON schema naming the units): one message per
  sample of every numeric stream and of ``markers``, fields as the trial schema (``t`` in s;
  NaN values left out of the message);
* ``/log`` (``foxglove.Log``): every row of every ``events`` stream (``name`` = source,
  ``file`` = kind: mode / log / contact / info);
* ``/contacts`` (``foxglove.Event``): the contact intervals the tool detects (the same method
  as ``metrics``), metadata ``method``, ``body``, ``duration_s``, ``mean_force_n``,
  ``peak_force_n``;
* metadata record ``ductam.trial``: name, task, mode, sources, the clock offsets applied.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ductam_logs import __version__
from ductam_logs.atomic import write_atomic
from ductam_logs.errors import ReportError
from ductam_logs.export.base import ExportFormat, FormatResult, safe_name, stream_keys
from ductam_logs.export.poses import PoseTrack, body_poses, reference_poses
from ductam_logs.export.prepare import PreparedTrial
from ductam_logs.model.schema import COLUMNS, StreamKind
from ductam_logs.model.trial import Stream, Trial

__all__ = ["time_origin_ns", "write_mcap"]

_LEVELS = {"debug": "Debug", "info": "Info", "warning": "Warning", "error": "Error"}


def time_origin_ns(trial: Trial) -> int:
    """Added to ``round(t * 1e9)`` to make every log time non-negative (MCAP times are uint64)."""
    start, _ = trial.time_span()
    return 0 if not math.isfinite(start) or start >= 0 else math.ceil(-start * 1e9)


def _ns(t: np.ndarray, origin: int) -> np.ndarray:
    return np.rint(t * 1e9).astype(np.int64) + origin


def _poses(fg: Any, ctx: Any, track: PoseTrack, origin: int) -> None:
    m = fg.messages
    pose_ch = fg.channels.PoseInFrameChannel(f"/{track.body}/pose", context=ctx)
    tf_ch = (None if track.body == "reference" else
             fg.channels.FrameTransformChannel(f"/{track.body}/transform", context=ctx))
    stamps = _ns(track.t, origin)
    for i in range(track.samples):
        ns = int(stamps[i])
        ts = m.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)
        x, y, z = (float(v) for v in track.xyz[i])
        qw, qx, qy, qz = (float(v) for v in track.q_wxyz[i])
        pose_ch.log(m.PoseInFrame(timestamp=ts, frame_id="world", pose=m.Pose(
            position=m.Vector3(x=x, y=y, z=z),
            orientation=m.Quaternion(x=qx, y=qy, z=qz, w=qw))), log_time=ns)
        if tf_ch is not None:
            tf_ch.log(m.FrameTransform(
                timestamp=ts, parent_frame_id="world", child_frame_id=track.body,
                translation=m.Vector3(x=x, y=y, z=z),
                rotation=m.Quaternion(x=qx, y=qy, z=qz, w=qw)), log_time=ns)
    pose_ch.close()
    if tf_ch is not None:
        tf_ch.close()


def _json_schema(stream: Stream) -> dict[str, Any]:
    props: dict[str, Any] = {}
    for col in COLUMNS[stream.kind]:
        props[col.name] = ({"type": "string", "description": col.doc} if col.is_text else
                           {"type": "number", "description": f"{col.doc} [{col.unit or '-'}]"})
    return {"type": "object", "title": f"ductam.{stream.kind.value}", "properties": props}


def _json_lines(stream: Stream) -> list[bytes]:
    """One JSON object per sample: every column of the schema with a value (NaN left out;
    columns without any value left out); floats as their shortest round-trip repr."""
    keys: list[str] = []
    cols: list[list[str]] = []
    for col in COLUMNS[stream.kind]:
        if col.is_text:
            vals = [json.dumps("" if pd.isna(v) else str(v))
                    for v in stream.data[col.name].astype(object)]
        else:
            a = stream.data[col.name].to_numpy(np.float64)
            fin = np.isfinite(a)
            if not fin.any():
                continue
            vals = [repr(v) if f else "" for v, f in zip(a.tolist(), fin.tolist(), strict=True)]
        keys.append(json.dumps(col.name))
        cols.append(vals)
    return [("{" + ",".join(f"{k}:{v}" for k, v in zip(keys, row, strict=True) if v)
             + "}").encode("utf-8") for row in zip(*cols, strict=True)]


def _series(fg: Any, ctx: Any, stream: Stream, key: str, origin: int) -> None:
    ch = fg.Channel(f"/{stream.body or 'trial'}/{stream.kind.value}/{key}",
                    schema=_json_schema(stream), context=ctx,
                    metadata={"source": stream.source, "topic": stream.topic,
                              "clock": stream.clock.source_clock,
                              "clock_offset_s": repr(stream.clock.offset_s)})
    stamps = _ns(stream.data["t"].to_numpy(np.float64), origin).tolist()
    for line, ns in zip(_json_lines(stream), stamps, strict=True):
        ch.log(line, log_time=ns)
    ch.close()


def _logs(fg: Any, ctx: Any, trial: Trial, origin: int) -> int:
    m = fg.messages
    ch = fg.channels.LogChannel("/log", context=ctx)
    n = 0
    for s in trial.find(StreamKind.EVENTS):
        stamps = _ns(s.data["t"].to_numpy(np.float64), origin)
        for i, (kind, level, text) in enumerate(zip(s.data["kind"].astype(object).fillna(""),
                                                    s.data["level"].astype(object).fillna(""),
                                                    s.data["text"].astype(object).fillna(""),
                                                    strict=True)):
            ns = int(stamps[i])
            lvl = getattr(m.LogLevel, _LEVELS.get(str(level), "Unknown"))
            ch.log(m.Log(timestamp=m.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000),
                         level=lvl, message=str(text), name=s.source, file=str(kind)),
                   log_time=ns)
            n += 1
    ch.close()
    return n


def _contacts(fg: Any, ctx: Any, trial: Trial, origin: int) -> tuple[int, str | None]:
    from ductam_logs.metrics.base import NotApplicable, Window
    from ductam_logs.metrics.summary import MetricOptions, compute_metrics

    result = compute_metrics(trial, Window(), MetricOptions(align=False)).contacts
    if isinstance(result, NotApplicable):
        return 0, result.reason
    m = fg.messages
    ch = fg.channels.EventChannel("/contacts", context=ctx)
    for c in result.contacts:
        a, b = (int(v) for v in _ns(np.array([c.start_s, c.end_s]), origin))
        meta = {"method": result.method.value, "body": c.body,
                "duration_s": repr(c.duration_s),
                "mean_force_n": "" if c.mean_force_n is None else repr(c.mean_force_n),
                "peak_force_n": "" if c.peak_force_n is None else repr(c.peak_force_n)}
        ch.log(m.Event(start_time=m.Timestamp(a // 1_000_000_000, a % 1_000_000_000),
                       end_time=m.Timestamp(b // 1_000_000_000, b % 1_000_000_000),
                       metadata=[m.KeyValuePair(key=k, value=v) for k, v in meta.items()]),
               log_time=a)
    ch.close()
    return len(result.contacts), None


def _metadata(prepared: PreparedTrial, origin: int) -> dict[str, str]:
    trial = prepared.trial
    return {"name": trial.meta.name, "task": trial.meta.task.value,
            "mode": trial.meta.mode.value, "vehicle_body": trial.meta.vehicle_body,
            "writer": f"ductam-logs {__version__}", "time_origin_ns": str(origin),
            "time": "log_time = round(t_trial_s * 1e9) + time_origin_ns",
            "sources": json.dumps([{"id": s.id, "path": s.path, "format": s.format,
                                    "role": s.role} for s in trial.sources]),
            "clock_shifts_s": json.dumps({s.source: s.offset_s for s in prepared.shifts}),
            "issues": str(len(trial.issues))}


def write_mcap(prepared: PreparedTrial, out_dir: Path, max_gap_s: float) -> FormatResult:
    """Write the MCAP of one trial (see module doc).

    Raises:
        ReportError: the Foxglove SDK is not installed (``pip install ductam-logs[foxglove]``).
    """
    try:
        import foxglove
        import foxglove.channels
        import foxglove.messages
    except ImportError as err:
        raise ReportError("--to mcap", "needs the Foxglove SDK: pip install "
                          "'ductam-logs[foxglove]' (foxglove-sdk)") from err
    trial = prepared.trial
    origin = time_origin_ns(trial)
    warnings: list[str] = []
    tracks = [body_poses(trial, s, max_gap_s) for s in prepared.poses]
    if prepared.reference is not None:
        tracks.append(reference_poses(trial, prepared.reference, max_gap_s))
    series = tuple(s for s in trial.streams if s.kind is not StreamKind.EVENTS and s.samples)
    found: list[tuple[int, str | None]] = []

    def write(tmp: Path) -> None:
        ctx = foxglove.Context()
        with foxglove.open_mcap(tmp, allow_overwrite=True, context=ctx) as writer:
            writer.write_metadata("ductam.trial", _metadata(prepared, origin))
            for track in tracks:
                if track.samples:
                    _poses(foxglove, ctx, track, origin)
            for s, key in zip(series, stream_keys(series), strict=True):
                _series(foxglove, ctx, s, key, origin)
            _logs(foxglove, ctx, trial, origin)
            found.append(_contacts(foxglove, ctx, trial, origin))

    path = write_atomic(out_dir / f"{safe_name(trial.meta.name)}.mcap", write)
    for track in tracks:
        if track.dropped:
            warnings.append(f"{trial.meta.name}: MCAP {track.body}: {track.dropped} poses left "
                            f"out (NaN position or no orientation within {max_gap_s} s)")
    if not prepared.poses:
        warnings.append(f"{trial.meta.name}: MCAP: no position stream: no pose topics")
    return FormatResult(ExportFormat.MCAP, (path,), tuple(warnings))
