"""DuctAM panels on analytic trials: tracking error, error classes, object motion, contact force,
duct speed against the push."""

from __future__ import annotations

import numpy as np
import report_trials as rt

from ductam_logs.model.trial import Mode
from ductam_logs.reports.panels.build import build_panels
from ductam_logs.reports.panels.ductam import error_classes
from ductam_logs.reports.panels.model import Panel, PanelKind


def _panel(panels: tuple[Panel, ...], key: str) -> Panel:
    return next(p for p in panels if p.key == key)


def test_tracking_error_is_the_constant_offset_of_the_figure8() -> None:
    ps = build_panels(rt.figure8(Mode.DUCT, offset_m=0.05))
    err = _panel(ps.panels, "ductam-error")
    table = err.tables[0]
    assert np.nanmax(np.abs(table.column("ex") - 5.0)) < 1e-9          # cm
    assert np.nanmax(np.abs(table.column("ey"))) < 1e-9
    path = _panel(ps.panels, "ductam-path-error")
    assert path.kind is PanelKind.XY and path.lines[-1].label == "setpoint"


def test_error_classes_split_at_the_percentiles() -> None:
    err = np.r_[np.linspace(0.0, 0.1, 101), np.nan]
    cls, labels = error_classes(err)
    assert cls[-1] == -1
    counts = np.bincount(cls[:-1].astype(int), minlength=4)
    assert counts.tolist() == [50, 25, 15, 11]        # edges 5, 7.5, 9 cm: [lo, hi) classes
    assert labels[0] == "|e_xy| 0.0-5.0 cm" and labels[-1].endswith("10.0 cm")


def test_cart_travel_contact_force_and_duct_speed_against_the_push() -> None:
    trial = rt.cart(contact=(3.0, 9.2))
    ps = build_panels(trial, [(3.0, 9.2)])
    travel = _panel(ps.panels, "ductam-object-0")
    v = travel.tables[0].column("v")
    assert abs(np.nanmax(v) - 2.0) < 1e-9 and abs(v[0]) < 1e-12       # carried 2 m
    force = _panel(ps.panels, "ductam-force")
    assert any(b.label == "contact" and b.start_s == 3.0 for b in force.bands)
    assert "estimate" in force.lines[0].label                          # no sensor in this trial
    scatter = _panel(ps.panels, "ductam-rpm-push")
    assert scatter.kind is PanelKind.SCATTER
    rpm = scatter.tables[0].column("rpm")
    assert np.nanmax(rpm) == 20000.0                   # ducts at 20k rpm in the contact
    assert "Tracking error" in {o.title for o in ps.omitted}            # no setpoint logged
