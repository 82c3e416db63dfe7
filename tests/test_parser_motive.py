"""OptiTrack Motive CSV parser on CSV text built here (formats 1.21 and 1.23)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ductam_logs.errors import ParseError
from ductam_logs.model.frames import FrameConvention
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import IssueKind, SourceData
from ductam_logs.parsers import PARSERS
from ductam_logs.parsers.base import ParseOptions
from ductam_logs.parsers.csv.motive import MotiveCsvParser

PARSER = MotiveCsvParser()


def meta_line(version: str = "1.21", rotation: str = "Quaternion", units: str = "Meters",
              rate: str = "120.000000", export_rate: str | None = None) -> str:
    export = export_rate or rate
    return (f"Format Version,{version},Take Name,Take 1,Take Notes,,Capture Frame Rate,{rate},"
            f"Export Frame Rate,{export},Capture Start Time,2016-01-05 03.49.50.755 PM,"
            f"Total Frames in Take,3,Total Exported Frames,3,Rotation Type,{rotation},"
            f"Length Units,{units},Coordinate Space,Global")


def motive_text(rows: list[list[object]], version: str = "1.21", rotation: str = "Quaternion",
                units: str = "Meters", labelled: bool = False, rate: str = "120.000000",
                export_rate: str | None = None, eol: str = "\r\n") -> str:
    """One rigid body 'Drone' (rotation X,Y,Z,W or X,Y,Z + position + mean error), a labelled
    marker 'Drone:M1' and an unlabelled marker 'Unlabeled:7'."""
    quat = rotation == "Quaternion"
    rot_axes = ["X", "Y", "Z", "W"] if quat else ["X", "Y", "Z"]
    n_rb = len(rot_axes) + 4
    types = ["Rigid Body"] * n_rb + ["Marker"] * 6
    names = ["Drone"] * n_rb + ["Drone:M1"] * 3 + ["Unlabeled:7"] * 3
    ids = ["1"] * n_rb + ["A1"] * 3 + ["B7"] * 3
    comps = ["Rotation"] * len(rot_axes) + ["Position"] * 3 + ["Mean Marker Error"] + \
        ["Position"] * 6
    axes = [*rot_axes, "X", "Y", "Z", "", "X", "Y", "Z", "X", "Y", "Z"]
    time_label = "Time (Seconds)" if labelled else "Time"

    def row(label: str, cells: list[str]) -> str:
        return ",".join(["", label, *cells]) if labelled and label else ",".join(["", "", *cells])

    lines = [meta_line(version, rotation, units, rate, export_rate), "",
             row("Type", types), row("Name", names), row("ID", ids), row("", comps),
             ",".join(["Frame", time_label, *axes])]
    lines += [",".join(str(c) for c in r) for r in rows]
    return eol.join(lines) + eol


def write(tmp_path: Path, text: str, name: str = "take.csv") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8", newline="")
    return p


def parse(path: Path, **kw: object) -> SourceData:
    return PARSER.parse(path, ParseOptions(**kw))  # type: ignore[arg-type]


def stream(data: SourceData, kind: StreamKind, body: str | None = None,
           topic: str | None = None):
    found = [s for s in data.streams if s.kind is kind and (body is None or s.body == body)
             and (topic is None or s.topic == topic)]
    assert found, f"no {kind} {body}: {[(s.kind, s.body, s.topic) for s in data.streams]}"
    return found[0]


def quat_row(frame: int, t: float, q_xyzw: tuple[float, ...], pos: tuple[float, ...],
             m1: tuple[object, ...] = (0.1, 0.2, 0.3),
             un: tuple[object, ...] = ("", "", "")) -> list[object]:
    return [frame, t, *q_xyzw, *pos, 0.0001, *m1, *un]


IDENTITY = (0.0, 0.0, 0.0, 1.0)


def test_quaternion_order_xyzw_to_wxyz_without_conversion(tmp_path: Path):
    q = (0.1, -0.2, 0.3)
    w = math.sqrt(1 - sum(c * c for c in q))
    rows = [quat_row(0, 0.0, (*q, w), (1, 2, 3))]
    data = parse(write(tmp_path, motive_text(rows)), frame=FrameConvention.ENU)
    att = stream(data, StreamKind.ATTITUDE, "vehicle").data
    np.testing.assert_allclose(att[["qw", "qx", "qy", "qz"]].to_numpy()[0], [w, *q], atol=1e-12)
    pos = stream(data, StreamKind.POSITION, "vehicle").data
    np.testing.assert_allclose(pos[["x", "y", "z"]].to_numpy()[0], [1, 2, 3])


def test_y_up_default_yaw_in_motive_xz_plane_is_yaw_about_our_z(tmp_path: Path):
    psi = 0.7  # rotation about Motive's vertical y axis
    q_motive = (0.0, math.sin(psi / 2), 0.0, math.cos(psi / 2))
    rows = [quat_row(0, 0.0, IDENTITY, (1.0, 2.0, 3.0)),
            quat_row(1, 1 / 120, q_motive, (1.0, 2.0, 3.0))]
    data = parse(write(tmp_path, motive_text(rows)))
    assert data.info.details["frame"] == "y_up"
    att = stream(data, StreamKind.ATTITUDE).data
    np.testing.assert_allclose(att[["qw", "qx", "qy", "qz"]].to_numpy()[1],
                               [math.cos(psi / 2), 0, 0, math.sin(psi / 2)], atol=1e-12)
    assert att["yaw"].iloc[1] == pytest.approx(psi)
    assert att["roll"].iloc[1] == pytest.approx(0, abs=1e-12)
    assert att["pitch"].iloc[1] == pytest.approx(0, abs=1e-12)
    # Motive (x, y up, z) -> ours (x, -z, y): height is Motive y
    pos = stream(data, StreamKind.POSITION).data
    np.testing.assert_allclose(pos[["x", "y", "z"]].to_numpy()[0], [1.0, -3.0, 2.0])
    mk = stream(data, StreamKind.MARKERS, "vehicle").data
    np.testing.assert_allclose(mk[["x", "y", "z"]].to_numpy()[0], [0.1, -0.3, 0.2])


def test_frame_option_overrides_y_up(tmp_path: Path):
    rows = [quat_row(0, 0.0, IDENTITY, (1.0, 2.0, 3.0))]
    pos = stream(parse(write(tmp_path, motive_text(rows)), frame=FrameConvention.ENU),
                 StreamKind.POSITION).data
    np.testing.assert_allclose(pos[["x", "y", "z"]].to_numpy()[0], [1.0, 2.0, 3.0])


@pytest.mark.parametrize(("units", "factor"), [("Millimeters", 1e-3), ("Centimeters", 1e-2),
                                               ("Meters", 1.0)])
def test_length_units(tmp_path: Path, units: str, factor: float):
    rows = [quat_row(0, 0.0, IDENTITY, (10.0, 20.0, 30.0))]
    data = parse(write(tmp_path, motive_text(rows, units=units)), frame=FrameConvention.ENU)
    pos = stream(data, StreamKind.POSITION).data
    np.testing.assert_allclose(pos[["x", "y", "z"]].to_numpy()[0],
                               np.array([10.0, 20.0, 30.0]) * factor)


def test_markers_labelled_unlabelled_and_gaps(tmp_path: Path):
    rows = [quat_row(0, 0.0, IDENTITY, (0, 0, 0), un=(1, 2, 3)),
            quat_row(1, 1 / 120, IDENTITY, (0, 0, 0), m1=("", "", "")),
            quat_row(2, 2 / 120, ("", "", "", ""), ("", "", ""))]
    data = parse(write(tmp_path, motive_text(rows)), frame=FrameConvention.ENU)
    m1 = stream(data, StreamKind.MARKERS, "vehicle", "Marker").data
    assert m1["marker"].tolist() == ["M1"] * 3
    assert m1["x"].isna().tolist() == [False, True, False]
    un = stream(data, StreamKind.MARKERS, "unlabeled").data
    assert un["marker"].tolist() == ["Unlabeled:7"] * 3
    np.testing.assert_allclose(un["x"], [1, np.nan, np.nan])
    gaps = {i.message: i.count for i in data.issues if i.kind is IssueKind.GAP}
    assert gaps == {
        "Rigid Body 'Drone': 1 of 3 samples missing (7 empty cells) in 1 gap(s)": 1,
        "Marker 'M1': 1 of 3 samples missing (3 empty cells) in 1 gap(s)": 1,
        "Marker 'Unlabeled:7': 2 of 3 samples missing (6 empty cells) in 1 gap(s)": 2,
    }
    att = stream(data, StreamKind.ATTITUDE).data
    assert att["qw"].isna().tolist() == [False, False, True]
    assert "Mean Marker Error=1" in data.info.details["skipped_columns"]


def test_format_123_labelled_rows_time_seconds_and_export_rate(tmp_path: Path):
    rows = [quat_row(5, 0.5, IDENTITY, (1, 2, 3)), quat_row(6, 0.6, IDENTITY, (1, 2, 3))]
    text = motive_text(rows, version="1.23", labelled=True, rate="30.000000",
                       export_rate="10.000000")
    assert ",Type,Rigid Body" in text and "Time (Seconds)" in text
    data = parse(write(tmp_path, text))
    pos = stream(data, StreamKind.POSITION, "vehicle")
    np.testing.assert_allclose(pos.data["t"], [0.0, 0.1])       # minus the first time
    assert pos.clock.source_clock == "motive_seconds"
    assert pos.clock.offset_s == pytest.approx(-0.5)
    assert data.info.details["rate_hz"] == "10"
    assert data.info.details["format_version"] == "1.23"
    explicit = parse(write(tmp_path, text, "b.csv"), clock_offset_s=1.0)
    np.testing.assert_allclose(stream(explicit, StreamKind.POSITION).data["t"], [1.5, 1.6])


def test_euler_rotation_type_degrees(tmp_path: Path):
    rows = [[0, 0.0, 0.0, 0.0, 90.0, 1, 2, 3, 0.0, 0.1, 0.2, 0.3, "", "", ""]]
    data = parse(write(tmp_path, motive_text(rows, rotation="XYZ")), frame=FrameConvention.ENU)
    att = stream(data, StreamKind.ATTITUDE).data
    np.testing.assert_allclose(att[["qw", "qx", "qy", "qz"]].to_numpy()[0],
                               [math.sqrt(0.5), 0, 0, math.sqrt(0.5)], atol=1e-12)
    assert any("Euler" in i.message for i in data.issues if i.kind is IssueKind.OTHER)


def test_garbage_cell_and_backwards_frames(tmp_path: Path):
    rows = [quat_row(0, 0.0, IDENTITY, (1, 0, 0)), quat_row(2, 2 / 120, IDENTITY, (3, 0, 0)),
            quat_row(1, 1 / 120, IDENTITY, ("oops", 0, 0))]
    data = parse(write(tmp_path, motive_text(rows)), frame=FrameConvention.ENU)
    pos = stream(data, StreamKind.POSITION).data
    np.testing.assert_allclose(pos["t"], [0, 1 / 120, 2 / 120])
    np.testing.assert_allclose(pos["x"], [1, np.nan, 3])
    kinds = {i.kind for i in data.issues}
    assert IssueKind.NON_MONOTONIC in kinds
    bad = [i for i in data.issues if i.kind is IssueKind.CORRUPTION]
    assert bad and "line 10" in bad[0].message and "'oops'" in bad[0].message


def test_single_rigid_body_mapping_and_two_bodies(tmp_path: Path):
    rows = [quat_row(0, 0.0, IDENTITY, (0, 0, 0))]
    path = write(tmp_path, motive_text(rows))
    assert stream(parse(path, bodies={"Drone": "drone2"}), StreamKind.POSITION).body == "drone2"
    two = "\n".join([
        meta_line(), "",
        ",," + ",".join(["Rigid Body"] * 14),
        ",," + ",".join(["DuctAM"] * 7 + ["cart"] * 7),
        ",," + ",".join(["1"] * 7 + ["2"] * 7),
        ",," + ",".join((["Rotation"] * 4 + ["Position"] * 3) * 2),
        "Frame,Time," + ",".join(["X", "Y", "Z", "W", "X", "Y", "Z"] * 2),
        "0,0.0,0,0,0,1,1,2,3,0,0,0,1,4,5,6", ""])
    p2 = write(tmp_path, two, "two.csv")
    assert {s.body for s in parse(p2).streams} == {"DuctAM", "cart"}
    mapped = parse(p2, bodies={"DuctAM": "vehicle"}, frame=FrameConvention.ENU)
    assert stream(mapped, StreamKind.POSITION, "vehicle").data["x"].iloc[0] == 1.0
    assert stream(mapped, StreamKind.POSITION, "cart").data["x"].iloc[0] == 4.0
    assert {s.body for s in parse(p2, topics=("cart",)).streams} == {"cart"}


def test_bad_input(tmp_path: Path):
    with pytest.raises(ParseError, match="empty"):
        parse(write(tmp_path, "", "e.csv"))
    old = "Format Version,1.1,Take Name,x\n\n"
    with pytest.raises(ParseError, match=r"version 1\.1 is not supported"):
        parse(write(tmp_path, old, "o.csv"))
    no_frame = meta_line() + "\n\n,,Rigid Body\n,,Drone\n"
    with pytest.raises(ParseError, match="no 'Frame,Time"):
        parse(write(tmp_path, no_frame, "n.csv"))
    with pytest.raises(ParseError, match="Format Version"):
        parse(write(tmp_path, "Objects\n100\n", "v.csv"))


def test_sniff_only_format_version(tmp_path: Path):
    rows = [quat_row(0, 0.0, IDENTITY, (0, 0, 0))]
    path = write(tmp_path, motive_text(rows))
    assert PARSER.sniff(path)
    assert not PARSERS["vicon-csv"].sniff(path)
    assert not PARSERS["force-csv"].sniff(path)
    assert not PARSER.sniff(write(tmp_path, "Objects\n100\n", "v.csv"))
    assert not PARSER.sniff(write(tmp_path, "time_s,force_g\n", "f.csv"))


def test_semicolon_motive_and_single_line_file(tmp_path: Path):
    rows = [quat_row(0, 0.0, IDENTITY, ("1,5", 0, 0))]
    text = motive_text(rows).replace(",", ";").replace(";5;", ",5;")
    data = parse(write(tmp_path, text), frame=FrameConvention.ENU)
    assert stream(data, StreamKind.POSITION).data["x"].iloc[0] == pytest.approx(1.5)
    with pytest.raises(ParseError, match="no 'Frame,Time"):
        parse(write(tmp_path, meta_line(), "one.csv"))


def test_nominal_rate_is_the_export_rate_where_times_are_rounded(tmp_path: Path):
    """A 360 Hz export whose times are rounded to ms: 1 / median dt says 333.3 Hz; the stream
    carries the header's 360 Hz and the mean rate stays near it."""
    n = 361
    rows = [quat_row(k, round(k / 360, 3), IDENTITY, (0, 0, 0)) for k in range(n)]
    data = parse(write(tmp_path, motive_text(rows, rate="360.000000")))
    pos = stream(data, StreamKind.POSITION, "vehicle")
    assert pos.nominal_rate_hz == 360.0
    t = pos.data["t"].to_numpy()
    assert 1 / np.median(np.diff(t)) == pytest.approx(333.333, abs=0.01)
    from ductam_logs.cli.inspect_cmd import StreamSummary

    summary = StreamSummary.of(pos)
    assert (summary.rate_hz, summary.rate_from) == (360.0, "nominal")
    assert summary.mean_rate_hz == pytest.approx((n - 1) / (t[-1] - t[0]), abs=1e-3)
    assert summary.mean_rate_hz == pytest.approx(360.0, abs=0.1)
