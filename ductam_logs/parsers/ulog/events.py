"""ULog events: logged text messages, DuctAM mode switches, PX4 navigation/arming changes.

All of a source's events go into one ``events`` stream (body ``""``), sorted by time:

* ``L`` / ``C`` logged messages -> kind ``log``; PX4 levels (ASCII '0'..'7') map to
  ``error`` (emergency..error), ``warning``, ``info`` (notice, info) and ``debug``. Terminal
  colour codes are removed; the text is otherwise the file's (data: escape before rendering).
* ``ductam_mode.mode`` (0 quad, 1 duct; see docs/manifest.md) -> kind ``mode`` with text
  ``quad`` / ``duct``, one row at the first message and at every change (the topic repeats at
  1 Hz).
* ``vehicle_status`` ``nav_state`` and ``arming_state`` changes -> kind ``info``.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from ductam_logs.model.schema import StreamKind
from ductam_logs.model.segments import NAV_STATE_NAMES
from ductam_logs.parsers.ulog.records import LoggedMessage
from ductam_logs.parsers.ulog.topics import Built, TopicTable, ULogContext

__all__ = ["build_events", "level_name"]

_ANSI: Final = re.compile(r"\x1b\[[0-9;?]*[ -/]*[@-~]")
_MODES: Final = {0: "quad", 1: "duct"}
_ARMED: Final = 2  # vehicle_status.ARMING_STATE_ARMED in every PX4 version
_NAV_STATES: Final = NAV_STATE_NAMES


def level_name(level: int) -> str:
    """The events ``level`` of a PX4 log level ('0'..'7' as ASCII, or 0..7)."""
    value = level - ord("0") if level >= ord("0") else level
    if value <= 3:
        return "error"
    if value == 4:
        return "warning"
    if value == 7:
        return "debug"
    return "info"


@dataclass
class _Rows:
    """Accumulates event rows from several topics."""

    t_us: list[npt.NDArray[np.float64]]
    kind: list[list[str]]
    level: list[list[str]]
    text: list[list[str]]
    topics: list[str]

    def add(self, topic: str, t_us: npt.NDArray[np.float64], kind: str, levels: list[str],
            texts: list[str]) -> None:
        if not texts:
            return
        self.t_us.append(t_us)
        self.kind.append([kind] * len(texts))
        self.level.append(levels)
        self.text.append(texts)
        self.topics.append(topic)


def _changes(values: npt.NDArray[np.int64]) -> npt.NDArray[np.intp]:
    """Indices of the first sample and of every sample whose value differs from the last."""
    if values.size == 0:
        return np.zeros(0, dtype=np.intp)
    return np.concatenate([[0], np.flatnonzero(np.diff(values) != 0) + 1]).astype(np.intp)


def _mode_rows(rows: _Rows, table: TopicTable) -> None:
    mode = table.raw("mode").astype(np.int64)
    idx = _changes(mode)
    texts = [_MODES.get(int(m), f"unknown mode {int(m)}") for m in mode[idx]]
    levels = ["info" if int(m) in _MODES else "warning" for m in mode[idx]]
    rows.add(table.topic, table.timestamps_us()[idx], "mode", levels, texts)


def _status_rows(rows: _Rows, table: TopicTable) -> None:
    t_us = table.timestamps_us()
    if table.has("nav_state"):
        nav = table.raw("nav_state").astype(np.int64)
        idx = _changes(nav)
        texts = [f"nav_state {int(v)}" + (f" ({_NAV_STATES[int(v)]})" if int(v) in _NAV_STATES
                                          else "") for v in nav[idx]]
        rows.add(table.topic, t_us[idx], "info", ["info"] * len(texts), texts)
    if table.has("arming_state"):
        armed = (table.raw("arming_state").astype(np.int64) == _ARMED).astype(np.int64)
        idx = _changes(armed)
        texts = ["armed" if a else "disarmed" for a in armed[idx]]
        rows.add(table.topic, t_us[idx], "info", ["info"] * len(texts), texts)


def build_events(ctx: ULogContext, logged: Sequence[LoggedMessage],
                 mode: TopicTable | None, status: TopicTable | None) -> Built:
    """The one events stream of a ULog (nothing when it has no events at all)."""
    rows = _Rows([], [], [], [], [])
    if logged:
        rows.add("logged_messages",
                 np.array([m.timestamp for m in logged], dtype=np.float64), "log",
                 [level_name(m.log_level) for m in logged],
                 [_ANSI.sub("", m.message).rstrip() for m in logged])
    if mode is not None and mode.has("mode"):
        _mode_rows(rows, mode)
    if status is not None:
        _status_rows(rows, status)
    if not rows.t_us:
        return Built()
    t_us = np.concatenate(rows.t_us)
    order = np.argsort(t_us, kind="stable")
    kinds = np.array([k for part in rows.kind for k in part], dtype=object)[order]
    levels = np.array([v for part in rows.level for v in part], dtype=object)[order]
    texts = np.array([v for part in rows.text for v in part], dtype=object)[order]
    topic = ",".join(dict.fromkeys(rows.topics))
    return ctx.stream(StreamKind.EVENTS, topic, t_us[order],
                      {"kind": kinds, "level": levels, "text": texts}, body="")
