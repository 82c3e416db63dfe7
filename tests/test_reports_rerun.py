"""Rerun recordings: read the .rrd back with rerun's own reader and check what it holds."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import report_trials as rt

from ductam_logs.errors import ReportError
from ductam_logs.model.schema import StreamKind
from ductam_logs.reports.content import TrialReport
from ductam_logs.reports.figures import Interval
from ductam_logs.reports.rerun_rec import ARROW_M_PER_N, duct_thrust_n, write_recording

pytest.importorskip("rerun", reason="rerun-sdk (extra 'rerun') is not installed")


def _chunks(path: Path) -> dict[str, list[Any]]:
    """Entity path -> its chunks, read with rerun.chunk.RrdReader (independent of our code)."""
    from rerun.chunk import RrdReader

    out: dict[str, list[Any]] = {}
    for chunk in RrdReader(path).stream():
        out.setdefault(chunk.entity_path, []).append(chunk)
    return out


def _column(chunks: list[Any], name: str) -> list[Any]:
    """All values of one component column (e.g. ``Transform3D:translation``) over chunks."""
    values: list[Any] = []
    for c in chunks:
        batch = c.to_record_batch()
        if name in batch.schema.names:
            values.extend(batch.column(name).to_pylist())
    return values


def _texts(chunks: list[Any], name: str) -> list[str]:
    """Text components: one list (batch) per row, flattened."""
    return [x for row in _column(chunks, name) for x in row]


def _times(chunks: list[Any], name: str) -> np.ndarray:
    out = []
    for c in chunks:
        batch = c.to_record_batch()
        if name in batch.schema.names and "trial_time" in batch.schema.names:
            out.extend(batch.column("trial_time").cast("int64").to_pylist())
    return np.asarray(out, dtype=np.float64) / 1e9


@pytest.fixture(scope="module")
def fig8_rrd(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Any]:
    trial = rt.figure8(offset_m=0.05)
    contacts = (Interval(2.0, 3.5, "wall"),)
    path = write_recording(TrialReport(trial, contacts=contacts),
                           tmp_path_factory.mktemp("rrd"))
    return path, trial


def test_recording_has_the_documented_entities(fig8_rrd: tuple[Path, Any]) -> None:
    from rerun.chunk import RrdReader

    path, _ = fig8_rrd
    reader = RrdReader(path)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    entities = set(_chunks(path))
    expected = {"/world", "/world/vehicle", "/world/vehicle/body", "/world/vehicle/ducts",
                "/world/reference", "/world/trail", "/events/contacts",
                "/plots/attitude/pitch", "/plots/attitude/roll", "/plots/rpm/duct5",
                "/plots/rpm/rotor1", "/plots/tracking/error_xy"}
    assert expected <= entities, expected - entities
    summary = reader.store().summary()                   # the footer/manifest is there
    assert "/world/vehicle" in summary


def test_world_is_z_up_and_vehicle_is_the_paper_box(fig8_rrd: tuple[Path, Any]) -> None:
    chunks = _chunks(fig8_rrd[0])
    view = _column(chunks["/world"], "ViewCoordinates:xyz")
    # rerun's ViewDir codes: Up = 1, Right = 3, Forward = 5 -> x right, y forward, z up
    assert list(np.asarray(view[0]).ravel()) == [3, 5, 1]
    half = np.asarray(_column(chunks["/world/vehicle/body"], "Boxes3D:half_sizes")[0])
    assert np.allclose(half.ravel(), [0.115, 0.110, 0.065])


def test_poses_and_series_match_the_trial(fig8_rrd: tuple[Path, Any]) -> None:
    path, trial = fig8_rrd
    chunks = _chunks(path)
    pos = trial.frame(StreamKind.POSITION)
    trans = np.asarray(_column(chunks["/world/vehicle"], "Transform3D:translation"))
    trans = trans.reshape(-1, 3)                         # one 3-vector per row
    assert trans.shape == (len(pos), 3)
    assert np.allclose(trans, pos[["x", "y", "z"]].to_numpy(), atol=1e-6)
    t = _times(chunks["/world/vehicle"], "Transform3D:translation")
    assert np.allclose(t, pos["t"].to_numpy(), atol=1e-9)
    quats = np.asarray(_column(chunks["/world/vehicle"], "Transform3D:quaternion")).reshape(-1, 4)
    att = trial.frame(StreamKind.ATTITUDE)
    assert np.allclose(np.abs(np.sum(quats * att[["qx", "qy", "qz", "qw"]].to_numpy(), axis=1)),
                       1.0, atol=1e-6)
    pitch = np.asarray(_column(chunks["/plots/attitude/pitch"], "Scalars:scalars")).ravel()
    assert np.allclose(pitch, np.degrees(att["pitch"].to_numpy()), atol=1e-9)
    err = np.asarray(_column(chunks["/plots/tracking/error_xy"], "Scalars:scalars")).ravel()
    assert np.allclose(err, 0.05, atol=1e-9)             # the analytic 5 cm offset


def test_duct_arrows_follow_the_thrust_model(fig8_rrd: tuple[Path, Any]) -> None:
    path, trial = fig8_rrd
    chunks = _chunks(path)
    rows = _column(chunks["/world/vehicle/ducts"], "Arrows3D:vectors")
    rpm = trial.frame(StreamKind.RPM)
    assert len(rows) == len(rpm)
    veh = trial.meta.vehicle
    k = 137
    fx = duct_thrust_n(rpm["rpm5"].to_numpy()[k], veh.duct_push_n_per_rpm2,
                       veh.duct_pull_n_per_rpm2)
    assert np.asarray(rows[k]).shape == (2, 3)
    assert np.asarray(rows[k])[0][0] == pytest.approx(float(fx) * ARROW_M_PER_N, rel=1e-6)
    reversed_row = int(np.argmin(rpm["rpm5"].to_numpy()))
    assert np.asarray(rows[reversed_row])[0][0] < 0      # reversed fans pull


def test_contacts_and_log_messages_are_text_logs(fig8_rrd: tuple[Path, Any]) -> None:
    chunks = _chunks(fig8_rrd[0])
    texts = _texts(chunks["/events/contacts"], "TextLog:text")
    assert len(texts) == 2 and "starts with wall" in texts[0] and "1.50 s" in texts[1]
    t = _times(chunks["/events/contacts"], "TextLog:text")
    assert np.allclose(sorted(t), [2.0, 3.5])


def test_objects_and_strange_names(tmp_path: Path) -> None:
    trial = rt.cart(subject="<script>/odd name")
    path = write_recording(TrialReport(trial, contacts=(Interval(3.0, 9.2),)), tmp_path)
    entities = set(_chunks(path))
    objects = [e for e in entities if e.startswith("/world/objects/")]
    assert any("script" in e for e in objects)
    assert path.parent == tmp_path.resolve()
    log = _texts(_chunks(path)["/events/log"], "TextLog:text")
    assert any("contact detected" in x for x in log)


def test_missing_rerun_is_a_clear_report_error(tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "rerun", None)      # import rerun -> ImportError
    with pytest.raises(ReportError, match=r"pip install ductam-logs\[rerun\]"):
        write_recording(TrialReport(rt.figure8()), tmp_path)


def test_trial_without_streams_still_records(tmp_path: Path) -> None:
    trial = rt.rig()
    only_force = trial.with_streams(tuple(trial.find(StreamKind.FORCE)))
    path = write_recording(TrialReport(only_force), tmp_path)
    chunks = _chunks(path)
    fx = np.asarray(_column(chunks["/plots/force/fx"], "Scalars:scalars")).ravel()
    assert fx.max() == pytest.approx(1367 * 9.80665 / 1000)
    assert "/world/vehicle" not in chunks


def test_blueprint_lays_out_the_3d_view_and_plots(fig8_rrd: tuple[Path, Any]) -> None:
    from rerun.chunk import RrdReader

    reader = RrdReader(fig8_rrd[0])
    views: dict[str, str] = {}
    for chunk in reader.stream(store=reader.blueprints()[0]):
        batch = chunk.to_record_batch()
        if "ViewBlueprint:class_identifier" in batch.schema.names:
            kind = batch.column("ViewBlueprint:class_identifier").to_pylist()[0]
            origin = batch.column("ViewBlueprint:space_origin").to_pylist()[0]
            views[str(np.asarray(origin).ravel()[0])] = str(np.asarray(kind).ravel()[0])
    assert views.get("/world") == "3D"
    assert views.get("/plots/attitude") == "TimeSeries"
    assert views.get("/plots/tracking") == "TimeSeries"
    assert views.get("/events") == "TextLog"


def test_markers_are_point_clouds_per_frame(tmp_path: Path) -> None:
    from ductam_logs.model.schema import make_frame
    from ductam_logs.model.trial import Stream

    t = np.repeat(np.arange(50) * 0.01, 3)                # 50 frames of 3 markers
    names = np.tile(["head", "left", "right"], 50)
    xyz = np.c_[np.arange(150) * 0.001, np.zeros(150), np.ones(150)]
    markers = Stream(StreamKind.MARKERS, "DuctAM", make_frame(StreamKind.MARKERS, t, {
        "marker": names, "x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]}), "vicon.csv", "markers")
    trial = rt.figure8()
    path = write_recording(TrialReport(trial.with_streams((*trial.streams, markers))), tmp_path)
    chunks = _chunks(path)["/world/markers/DuctAM"]
    rows = _column(chunks, "Points3D:positions")
    rows = [r for r in rows if r is not None]
    assert len(rows) == 50 and all(len(r) == 3 for r in rows)
    assert np.allclose(np.asarray(rows[10]), xyz[30:33])


def _with_arming(trial: Any) -> Any:
    from ductam_logs.model.schema import make_frame
    from ductam_logs.model.trial import Stream

    ev = Stream(StreamKind.EVENTS, "vehicle", make_frame(StreamKind.EVENTS, [0.5, 0.6, 11.0], {
        "kind": ["info", "info", "info"], "level": ["info"] * 3,
        "text": ["armed", "nav_state 14 (OFFBOARD)", "disarmed"]}), "flight.ulg",
        "vehicle_status")
    return trial.with_streams((*trial.streams, ev))


def test_position_yaw_states_and_the_html_panels_on_one_timeline(tmp_path: Path) -> None:
    from ductam_logs.reports.panels.build import build_panels
    from ductam_logs.reports.panels.model import PanelKind

    trial = _with_arming(rt.cart())
    report = TrialReport(trial, contacts=(Interval(3.0, 9.2, "cart"),))
    chunks = _chunks(write_recording(report, tmp_path))
    pos = trial.frame(StreamKind.POSITION)
    x = np.asarray(_column(chunks["/plots/position/x"], "Scalars:scalars")).ravel()
    assert np.allclose(x, pos["x"].to_numpy())                           # full rate, as logged
    t = _times(chunks["/plots/position/x"], "Scalars:scalars")
    assert np.allclose(t, pos["t"].to_numpy(), atol=1e-9)
    yaw = np.asarray(_column(chunks["/plots/attitude/yaw"], "Scalars:scalars")).ravel()
    assert yaw.size == len(pos) and np.allclose(yaw, 0.0)
    armed = _texts(chunks["/state/armed"], "StateChange:state")
    assert armed == ["armed", "disarmed"]
    assert np.allclose(_times(chunks["/state/armed"], "StateChange:state"), [0.5, 11.0])
    assert _texts(chunks["/state/flight_mode"], "StateChange:state") == ["OFFBOARD"]
    assert _texts(chunks["/state/duct_mode"], "StateChange:state") == ["duct"]
    # every time panel of the HTML page is there, with its decimated series' finite rows
    panels = [p for p in build_panels(trial, [(3.0, 9.2)]).panels if p.kind is PanelKind.TIME]
    keys = {p.split("/")[2] for p in chunks if p.startswith("/panels/")}
    assert keys == {p.key for p in panels}
    travel = next(p for p in panels if p.key == "ductam-object-0")
    got = np.asarray(_column(chunks["/panels/ductam-object-0/cart"], "Scalars:scalars")).ravel()
    want = travel.tables[0].column("v")
    assert np.allclose(got, want[np.isfinite(want)])


def test_blueprint_opens_on_the_headline_tab(tmp_path: Path) -> None:
    from rerun.chunk import RrdReader

    path = write_recording(TrialReport(_with_arming(rt.cart())), tmp_path)
    reader = RrdReader(path)
    views: dict[str, str] = {}
    names: list[str] = []
    containers: dict[str, str] = {}
    active: list[str] = []
    for chunk in reader.stream(store=reader.blueprints()[0]):
        batch = chunk.to_record_batch()
        if "ContainerBlueprint:display_name" in batch.schema.names:
            containers[str(np.asarray(batch.column("ContainerBlueprint:display_name")
                                      .to_pylist()[0]).ravel()[0])] = chunk.entity_path
        if "ContainerBlueprint:active_tab" in batch.schema.names:
            active += [str(np.asarray(v).ravel()[0]) for v in
                       batch.column("ContainerBlueprint:active_tab").to_pylist() if v]
        if "ViewBlueprint:class_identifier" in batch.schema.names:
            kind = batch.column("ViewBlueprint:class_identifier").to_pylist()[0]
            origin = batch.column("ViewBlueprint:space_origin").to_pylist()[0]
            views[str(np.asarray(origin).ravel()[0])] = str(np.asarray(kind).ravel()[0])
        for col in batch.schema.names:
            if col.endswith("display_name"):
                names += [str(np.asarray(v).ravel()[0]) for v in batch.column(col).to_pylist()
                          if v is not None]
    assert views.get("/plots/position") == "TimeSeries"
    assert views.get("/state") == "StateTimeline"
    assert views.get("/panels/ductam-force") == "TimeSeries"
    assert "headline" in names and "panels" in names
    assert [f"/{a.lstrip('/')}" for a in active] == [containers["headline"]]  # the open tab


def test_states_come_from_the_flight_segments_when_the_parser_read_them(tmp_path: Path) -> None:
    from dataclasses import replace

    from ductam_logs.model.segments import FlightSegments, Interval, SegmentKind

    seg = FlightSegments(intervals=(
        Interval(SegmentKind.ARMING, "armed", 0.25, 8.0, "flight.ulg", "vehicle_status"),
        Interval(SegmentKind.ARMING, "disarmed", 8.0, 12.0, "flight.ulg", "vehicle_status"),
        Interval(SegmentKind.FLIGHT_MODE, "POSCTL", 0.25, 12.0, "flight.ulg", "vehicle_status")))
    trial = replace(_with_arming(rt.cart()), segments=seg)     # segments win over the events
    chunks = _chunks(write_recording(TrialReport(trial), tmp_path))
    assert _texts(chunks["/state/armed"], "StateChange:state") == ["armed", "disarmed"]
    assert np.allclose(_times(chunks["/state/armed"], "StateChange:state"), [0.25, 8.0])
    assert _texts(chunks["/state/flight_mode"], "StateChange:state") == ["POSCTL"]
    assert "/state/duct_mode" not in chunks


def test_recording_written_beside_the_page_by_a_child_is_the_same(tmp_path: Path) -> None:
    """``report_trial(..., jobs=2)`` writes the .rrd in a forked process while it writes the
    page: the same page byte for byte, and a recording with the same entities and values."""
    from ductam_logs.reports.pipeline import report_trial

    trial = rt.figure8(offset_m=0.05)
    one = report_trial(trial, tmp_path / "one", "f8", ["html", "rerun"])
    two = report_trial(trial, tmp_path / "two", "f8", ["html", "rerun"], jobs=2)
    assert [p.name for p in two.outputs] == [p.name for p in one.outputs] == ["f8.html",
                                                                             "f8.rrd"]
    assert two.outputs[0].read_bytes() == one.outputs[0].read_bytes()
    a, b = _chunks(one.outputs[1]), _chunks(two.outputs[1])
    assert set(a) == set(b) and "/world/vehicle" in a
    for entity in ("/world/vehicle", "/plots/attitude/pitch", "/plots/rpm/rotor1"):
        for column in {n for c in a[entity] for n in c.to_record_batch().schema.names
                       if not n.startswith(("log_", "rerun."))}:
            assert _column(b[entity], column) == _column(a[entity], column), (entity, column)


def test_error_of_the_recording_child_reaches_the_caller(tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    import threading

    from ductam_logs.reports import pipeline

    def broken(*args: Any, **kwargs: Any) -> Path:
        raise ReportError(tmp_path / "f8.rrd", "disk full (test)")

    monkeypatch.setattr(pipeline, "write_recording", broken)
    if threading.active_count() == 1:         # the child is forked only without threads
        with pytest.raises(ReportError, match="disk full"):
            pipeline.report_trial(rt.figure8(), tmp_path, "f8", ["html", "rerun"], jobs=2)
        assert (tmp_path / "f8.html").is_file()   # the page is still written
