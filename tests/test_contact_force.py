"""Contact force metrics on analytic force signals: impulse, tare, force-tracking error."""

from __future__ import annotations

import numpy as np
import pytest

from ductam_logs.metrics.base import NotApplicable
from ductam_logs.metrics.catalog import metrics_json
from ductam_logs.metrics.contact import Contact, ContactMethod
from ductam_logs.metrics.contact_force import contact_forces
from ductam_logs.metrics.summary import compute_metrics
from ductam_logs.model.schema import StreamKind, make_frame
from ductam_logs.model.trial import Clock, Mode, Stream, Task, Trial, TrialMeta

TARE = np.array([0.3, -0.4, 0.0])          # |tare| = 0.5 N


def _force(t: np.ndarray, f: np.ndarray, topic: str) -> Stream:
    return Stream(StreamKind.FORCE, "vehicle", make_frame(StreamKind.FORCE, t, {
        "fx": f[:, 0], "fy": f[:, 1], "fz": f[:, 2]}), "ft.csv", topic, Clock("csv_seconds", 0))


def _trial(command: bool) -> Trial:
    t = np.arange(0.0, 10.0, 0.001)
    push = np.where((t >= 3.0) & (t <= 5.0), 6.0, 0.0)       # 6 N along x for 2 s
    f = np.c_[push, np.zeros_like(t), np.zeros_like(t)] + TARE
    streams = [_force(t, f, "wrench")]
    if command:
        cmd = np.where((t >= 2.5) & (t <= 5.5), 5.0, 0.0)     # planned 5 N
        streams.append(_force(t, np.c_[cmd, 0 * t, 0 * t], "wrench_setpoint"))
    return Trial(TrialMeta(name="push", task=Task.CART, mode=Mode.DUCT), (), tuple(streams))


def test_impulse_tare_and_tracking_error_match_the_analytic_push() -> None:
    res = contact_forces(_trial(True), [Contact(3.0, 5.0, None, None,
                                                ContactMethod.FORCE_SENSOR)])
    assert not isinstance(res, NotApplicable)
    (c,) = res.contacts
    assert c.tare_n == pytest.approx(0.5, abs=1e-9)
    assert c.tare_xyz_n == pytest.approx(tuple(TARE), abs=1e-9)
    # |(6 + 0.3 - 0.3, -0.4 + 0.4, 0)| = 6 N over 2 s
    assert c.impulse_ns == pytest.approx(12.0, rel=1e-3)
    assert c.tracking_rmse_n == pytest.approx(1.0, abs=1e-3)       # 6 N measured vs 5 planned
    assert res.command_source == "ft.csv:wrench_setpoint"


def test_without_a_command_the_tracking_error_says_why() -> None:
    res = contact_forces(_trial(False), [Contact(3.0, 5.0, None, None,
                                                 ContactMethod.FORCE_SENSOR)])
    assert not isinstance(res, NotApplicable)
    assert res.tracking_rmse_n is None and "no commanded" in res.command_reason
    assert contact_forces(_trial(False), []) == NotApplicable("no contact detected")


def test_the_catalog_reports_them_from_detected_contacts() -> None:
    doc = metrics_json(compute_metrics(_trial(True)))
    assert doc["contact_impulse_ns"] == pytest.approx(12.0, rel=0.02)
    assert doc["force_sensor_tare_n"] == pytest.approx(0.5, abs=1e-6)
    assert doc["force_tracking_rmse_n"] == pytest.approx(1.0, abs=0.05)
    assert len(doc["contact_forces"]) == 1
    doc = metrics_json(compute_metrics(_trial(False)))
    assert doc["force_tracking_rmse_n"] is None
    assert "commanded" in doc["null_reasons"]["force_tracking_rmse_n"]
