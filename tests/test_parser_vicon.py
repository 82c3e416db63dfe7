"""Vicon Nexus / Tracker CSV parser on CSV text built here (every quirk of the format).

Expected quaternions are computed with the small independent quaternion algebra below (no
scipy, no project code), so a wrong convention in the parser cannot cancel out.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ductam_logs.errors import ParseError
from ductam_logs.model.frames import FrameConvention
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import IssueKind, SourceData
from ductam_logs.parsers import PARSERS, detect
from ductam_logs.parsers.base import ParseOptions
from ductam_logs.parsers.csv.vicon import ViconCsvParser

PARSER = ViconCsvParser()


# ----------------------------------------------------------------- independent quaternion math
def qmul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def q_axis_angle(axis: tuple[float, float, float], angle: float) -> tuple[float, ...]:
    n = math.sqrt(sum(c * c for c in axis))
    s = math.sin(angle / 2) / n
    return (math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s)


def same_rotation(q: np.ndarray, expected: tuple[float, ...], tol: float = 1e-6) -> bool:
    e = np.asarray(expected) / np.linalg.norm(expected)
    return bool(abs(abs(float(np.dot(q, e))) - 1.0) < tol)


# ----------------------------------------------------------------- file builders
def tracker_text(rows: list[list[object]], bodies: tuple[str, ...] = ("DasKebab2:DasKebab2",),
                 units: tuple[str, str] = ("rad", "mm"), section: str = "Objects",
                 rate: str = "100", sep: str = ",", eol: str = "\n") -> str:
    """A Tracker-style export: per body RX,RY,RZ,TX,TY,TZ; rows are full cell lists."""
    n = 2 + 6 * len(bodies)
    names = ["", ""]
    for b in bodies:
        names += [f"Global Angle {b}", "", "", "", "", ""]
    labels = ["Frame", "Sub Frame"] + ["RX", "RY", "RZ", "TX", "TY", "TZ"] * len(bodies)
    unit_row = ["", ""] + [units[0]] * 3 * 0 + ([units[0]] * 3 + [units[1]] * 3) * len(bodies)
    lines = [section + sep * (n - 1), rate + sep * (n - 1), sep.join(names), sep.join(labels),
             sep.join(unit_row)]
    lines += [sep.join(str(c) for c in r) for r in rows]
    return eol.join(lines) + eol + eol


def write(tmp_path: Path, text: str, name: str = "take.csv") -> Path:
    p = tmp_path / name
    p.write_bytes(text.encode("utf-8"))
    return p


def parse(path: Path, **kw: object) -> SourceData:
    return PARSER.parse(path, ParseOptions(**kw))  # type: ignore[arg-type]


def stream(data: SourceData, kind: StreamKind, body: str | None = None):
    found = [s for s in data.streams if s.kind is kind and (body is None or s.body == body)]
    assert found, f"no {kind} stream for {body}: {[(s.kind, s.body) for s in data.streams]}"
    return found[0]


def issues(data: SourceData, kind: IssueKind) -> list:
    return [i for i in data.issues if i.kind is kind]


# ----------------------------------------------------------------- Tracker objects
def test_tracker_positions_mm_to_m_time_from_frames_and_single_body_is_vehicle(tmp_path: Path):
    rows = [[f, 0, 0, 0, 0, 1000.0 * f, -250.5, 409.832] for f in range(1, 6)]
    data = parse(write(tmp_path, tracker_text(rows)))
    pos = stream(data, StreamKind.POSITION, "vehicle")
    np.testing.assert_allclose(pos.data["t"], [0.0, 0.01, 0.02, 0.03, 0.04])
    np.testing.assert_allclose(pos.data["x"], [1.0, 2.0, 3.0, 4.0, 5.0])
    np.testing.assert_allclose(pos.data["y"], -0.2505)
    np.testing.assert_allclose(pos.data["z"], 0.409832)
    assert pos.clock.source_clock == "vicon_frame" and pos.clock.offset_s == 0.0
    assert pos.topic == "Objects"
    assert data.info.details["sections"] == "Objects"
    assert data.info.details["frames"].startswith("Objects=1-5")
    assert not data.issues


@pytest.mark.parametrize(("unit", "factor"), [("mm", 1e-3), ("cm", 1e-2), ("m", 1.0)])
def test_length_units_from_units_row(tmp_path: Path, unit: str, factor: float):
    rows = [[1, 0, 0, 0, 0, 12.5, -3.0, 7.0]]
    data = parse(write(tmp_path, tracker_text(rows, units=("rad", unit))))
    pos = stream(data, StreamKind.POSITION)
    np.testing.assert_allclose(pos.data[["x", "y", "z"]].to_numpy()[0],
                               np.array([12.5, -3.0, 7.0]) * factor)


def test_helical_rotation_vector_gives_known_quaternion(tmp_path: Path):
    axis = (1.0, -2.0, 0.5)
    angle = 1.1
    n = math.sqrt(sum(a * a for a in axis))
    rv = [a / n * angle for a in axis]
    rows = [[1, 0, 0.0, 0.0, math.pi / 2, 0, 0, 0], [2, 0, *rv, 0, 0, 0]]
    data = parse(write(tmp_path, tracker_text(rows)))
    q = stream(data, StreamKind.ATTITUDE).data[["qw", "qx", "qy", "qz"]].to_numpy()
    assert same_rotation(q[0], q_axis_angle((0, 0, 1), math.pi / 2))
    assert same_rotation(q[1], q_axis_angle(axis, angle))
    att = stream(data, StreamKind.ATTITUDE).data
    assert att["yaw"].iloc[0] == pytest.approx(math.pi / 2)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0)


def test_euler_xyz_option_gives_known_quaternion(tmp_path: Path):
    a, b, c = 0.3, -0.4, 1.2
    rows = [[1, 0, a, b, c, 0, 0, 0]]
    path = write(tmp_path, tracker_text(rows))
    q = stream(parse(path, rotation="euler_xyz"), StreamKind.ATTITUDE).data
    expected = qmul(qmul(q_axis_angle((1, 0, 0), a), q_axis_angle((0, 1, 0), b)),
                    q_axis_angle((0, 0, 1), c))
    assert same_rotation(q[["qw", "qx", "qy", "qz"]].to_numpy()[0], expected)
    # the same cells read as helical are a different rotation
    qh = stream(parse(path), StreamKind.ATTITUDE).data[["qw", "qx", "qy", "qz"]].to_numpy()[0]
    assert not same_rotation(qh, expected, tol=1e-3)


def test_degrees_and_radians_from_units_row(tmp_path: Path):
    rad = [[1, 0, 0.2, -0.1, 0.7, 0, 0, 0]]
    deg = [[1, 0, *(math.degrees(v) for v in (0.2, -0.1, 0.7)), 0, 0, 0]]
    q_rad = stream(parse(write(tmp_path, tracker_text(rad), "r.csv")), StreamKind.ATTITUDE).data
    q_deg = stream(parse(write(tmp_path, tracker_text(deg, units=("deg", "mm")), "d.csv")),
                   StreamKind.ATTITUDE).data
    np.testing.assert_allclose(q_deg[["qw", "qx", "qy", "qz"]].to_numpy(),
                               q_rad[["qw", "qx", "qy", "qz"]].to_numpy(), atol=1e-12)


def test_unknown_rotation_option_is_a_parse_error(tmp_path: Path):
    path = write(tmp_path, tracker_text([[1, 0, 0, 0, 0, 0, 0, 0]]))
    with pytest.raises(ParseError, match="rotation option 'quat'"):
        parse(path, rotation="quat")


def test_gaps_are_nan_and_reported_per_body(tmp_path: Path):
    rows = [[1, 0, 0, 0, 0, 1, 2, 3], [2, 0, "", "", "", "", "", ""],
            [3, 0, "", "", "", "", "", ""], [4, 0, 0, 0, 0, 1, 2, 3], [5, 0, 0, 0, 0, 1, "", 3]]
    data = parse(write(tmp_path, tracker_text(rows)))
    pos = stream(data, StreamKind.POSITION).data
    assert pos["x"].isna().tolist() == [False, True, True, False, False]
    assert pos["y"].isna().tolist() == [False, True, True, False, True]
    att = stream(data, StreamKind.ATTITUDE).data
    assert att["qw"].isna().tolist() == [False, True, True, False, False]
    gaps = issues(data, IssueKind.GAP)
    assert len(gaps) == 1
    assert gaps[0].count == 3
    assert "13 empty cells" in gaps[0].message
    assert gaps[0].t_start_s == pytest.approx(0.01)
    assert gaps[0].duration_s == pytest.approx(0.03)


def test_crlf_and_comma_padded_rows(tmp_path: Path):
    rows = [[f, 0, 0, 0, 0, f, 2, 3, "", "", ""] for f in range(1, 4)]
    data = parse(write(tmp_path, tracker_text(rows, eol="\r\n")))
    pos = stream(data, StreamKind.POSITION).data
    np.testing.assert_allclose(pos["x"], [0.001, 0.002, 0.003])
    assert not issues(data, IssueKind.OTHER)  # padding is not data


def test_semicolon_delimiter_with_decimal_comma(tmp_path: Path):
    rows = [["1", "0", "0,5", "0", "0", "1234,5", "-2,25", "7,23023e-006"],
            ["2", "0", "0,5", "0", "0", "1235,5", "-2,25", "1,5E+003"]]
    data = parse(write(tmp_path, tracker_text(rows, sep=";")))
    pos = stream(data, StreamKind.POSITION).data
    np.testing.assert_allclose(pos["x"], [1.2345, 1.2355])
    np.testing.assert_allclose(pos["y"], -0.00225)
    np.testing.assert_allclose(pos["z"], [7.23023e-9, 1.5])
    assert data.info.details["delimiter"] == ";"
    q = stream(data, StreamKind.ATTITUDE).data
    assert same_rotation(q[["qw", "qx", "qy", "qz"]].to_numpy()[0], q_axis_angle((1, 0, 0), 0.5))


def test_windows_exponents_and_nan_spellings(tmp_path: Path):
    assert float("7.23023e-006") == pytest.approx(7.23023e-6)
    rows = [[1, 0, "7.23023e-006", "-1.5e-003", 0, "1.2E+003", "1.#QNAN", 0]]
    data = parse(write(tmp_path, tracker_text(rows)))
    pos = stream(data, StreamKind.POSITION).data
    assert pos["x"].iloc[0] == pytest.approx(1.2)
    assert np.isnan(pos["y"].iloc[0])
    assert not issues(data, IssueKind.CORRUPTION)


def test_garbage_cell_is_nan_and_named(tmp_path: Path):
    rows = [[1, 0, 0, 0, 0, 1, 2, 3], [2, 0, 0, 0, 0, "abc", 2, 3], [3, 0, 0, 0, 0, 1, 2, 3]]
    data = parse(write(tmp_path, tracker_text(rows)))
    pos = stream(data, StreamKind.POSITION).data
    assert pos["x"].isna().tolist() == [False, True, False]
    bad = issues(data, IssueKind.CORRUPTION)
    assert len(bad) == 1 and bad[0].count == 1
    assert "line 7" in bad[0].message and "TX" in bad[0].message and "'abc'" in bad[0].message


def test_non_monotonic_frames_are_sorted_and_warned(tmp_path: Path):
    rows = [[f, 0, 0, 0, 0, 1000.0 * f, 0, 0] for f in (1, 2, 5, 3, 4)]
    data = parse(write(tmp_path, tracker_text(rows)))
    pos = stream(data, StreamKind.POSITION).data
    np.testing.assert_allclose(pos["t"], [0, 0.01, 0.02, 0.03, 0.04])
    np.testing.assert_allclose(pos["x"], [1, 2, 3, 4, 5])
    warn = issues(data, IssueKind.NON_MONOTONIC)
    assert len(warn) == 1 and "backwards 1" in warn[0].message


def test_truncated_last_row_is_kept_and_reported(tmp_path: Path):
    text = tracker_text([[1, 0, 0, 0, 0, 1, 2, 3], [2, 0, 0, 0, 0, 1, 2, 3]])
    text = text.rstrip("\n") + "\n3,0,0.01,0.02,0.0"  # cut mid-row, no newline
    data = parse(write(tmp_path, text))
    pos = stream(data, StreamKind.POSITION).data
    assert len(pos) == 3 and pos["x"].isna().tolist() == [False, False, True]
    assert len(issues(data, IssueKind.TRUNCATED)) == 1


def test_rows_without_frame_number_are_dropped_and_counted(tmp_path: Path):
    rows = [[1, 0, 0, 0, 0, 1, 2, 3], ["x", 0, 0, 0, 0, 1, 2, 3], [3, 0, 0, 0, 0, 1, 2, 3]]
    data = parse(write(tmp_path, tracker_text(rows)))
    assert stream(data, StreamKind.POSITION).samples == 2
    lost = issues(data, IssueKind.SAMPLES_LOST)
    assert lost and lost[0].count == 1


def test_clock_offset_option(tmp_path: Path):
    data = parse(write(tmp_path, tracker_text([[10, 0, 0, 0, 0, 0, 0, 0],
                                               [11, 0, 0, 0, 0, 0, 0, 0]])),
                 clock_offset_s=2.5)
    pos = stream(data, StreamKind.POSITION)
    np.testing.assert_allclose(pos.data["t"], [2.5, 2.51])
    assert pos.clock.offset_s == 2.5 and data.info.clock.offset_s == 2.5


def test_frame_option_overrides_enu(tmp_path: Path):
    path = write(tmp_path, tracker_text([[1, 0, 0, 0, 0, 1000, 2000, 3000]]))
    pos = stream(parse(path, frame=FrameConvention.NED_FLIP), StreamKind.POSITION).data
    np.testing.assert_allclose(pos[["x", "y", "z"]].to_numpy()[0], [1, -2, -3])


# ----------------------------------------------------------------- body naming
def test_two_bodies_keep_names_and_manifest_maps_vehicle(tmp_path: Path):
    rows = [[1, 0, 0, 0, 0, 1000, 0, 0, 0, 0, 0, 2000, 0, 0]]
    path = write(tmp_path, tracker_text(rows, bodies=("DuctAM:DuctAM", "cart:cart")))
    plain = parse(path)
    assert {s.body for s in plain.streams} == {"DuctAM", "cart"}
    mapped = parse(path, bodies={"DuctAM": "vehicle"})
    assert stream(mapped, StreamKind.POSITION, "vehicle").data["x"].iloc[0] == 1.0
    assert stream(mapped, StreamKind.POSITION, "cart").data["x"].iloc[0] == 2.0


def test_single_body_explicit_mapping_wins(tmp_path: Path):
    path = write(tmp_path, tracker_text([[1, 0, 0, 0, 0, 0, 0, 0]], bodies=("box:box",)))
    assert {s.body for s in parse(path, bodies={"box": "crate"}).streams} == {"crate"}
    # a manifest naming another subject as the vehicle: the lone body keeps its name
    assert {s.body for s in parse(path, bodies={"DuctAM": "vehicle"}).streams} == {"box"}


def test_segments_subject_and_segment_names_and_degrees(tmp_path: Path):
    text = ("Segments\n100\n,,Subject01:L_Foot,,,,,,Subject01:Root,,,,,\n"
            "Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ,RX,RY,RZ,TX,TY,TZ\n"
            ",,deg,deg,deg,mm,mm,mm,deg,deg,deg,mm,mm,mm\n"
            "1,0,0,0,90,1,2,3,0,0,0,4,5,6\n\n")
    data = parse(write(tmp_path, text))
    assert {s.body for s in data.streams} == {"Subject01/L_Foot", "Subject01/Root"}
    att = stream(data, StreamKind.ATTITUDE, "Subject01/L_Foot").data
    assert att["yaw"].iloc[0] == pytest.approx(math.pi / 2)


def test_topics_select_subjects(tmp_path: Path):
    rows = [[1, 0, 0, 0, 0, 1000, 0, 0, 0, 0, 0, 2000, 0, 0]]
    path = write(tmp_path, tracker_text(rows, bodies=("DuctAM:DuctAM", "cart:cart")))
    data = parse(path, topics=("cart",))
    assert {s.body for s in data.streams} == {"cart"}


# ----------------------------------------------------------------- Nexus, several sections
NEXUS = """Devices,,,,,,,,,,,
1000,,,,,,,,,,,
,,Plate 1 - Force,,,Plate 1 - Moment,,,Plate 1 - CoP,,,EMG - Voltage
Frame,Sub Frame,Fx,Fy,Fz,Mx,My,Mz,Cx,Cy,Cz,EMG1
,,N,N,N,N.mm,N.mm,N.mm,mm,mm,mm,V
{devices}
,,,,,,,,,,,
Joints
100
,,Sub:LHip,,
Frame,Sub Frame,RX,RY,RZ
,,deg,deg,deg
1,0,1,2,3
2,0,1,2,3

Model Outputs
100
,,Sub:LAnkleAngles,,,Sub:LHJC,,
Frame,Sub Frame,X,Y,Z,X,Y,Z
,,deg,deg,deg,mm,mm,mm
1,0,10,20,30,100,200,300
2,0,11,21,31,101,201,301

Segments
100
,,Sub:Pelvis,,,,,
Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ
,,deg,deg,deg,mm,mm,mm
1,0,0,0,0,10,20,30
2,0,0,0,0,11,21,31

Trajectories
100
,,Sub:LASI,,,Sub:RASI,,,*7,,
Frame,Sub Frame,X,Y,Z,X,Y,Z,X,Y,Z
,,mm,mm,mm,mm,mm,mm,mm,mm,mm
1,0,1,2,3,4,5,6,,,
2,0,1.5,2.5,3.5,,,,7,8,9
"""


def nexus_devices() -> str:
    rows = []
    for frame in (1, 2):
        for sub in range(10):
            k = (frame - 1) * 10 + sub
            rows.append(f"{frame},{sub},{k},{-k},{2 * k},{1000 * k},0,-500,1,2,3,0.1")
    return "\n".join(rows)


def test_nexus_sections_devices_with_sub_frames_and_moment_units(tmp_path: Path):
    data = parse(write(tmp_path, NEXUS.format(devices=nexus_devices())))
    assert data.info.details["sections"] == "Devices, Joints, Model Outputs, Segments, Trajectories"
    force = stream(data, StreamKind.FORCE, "Plate 1")
    t = force.data["t"].to_numpy()
    np.testing.assert_allclose(t, np.arange(20) / 1000.0, atol=1e-12)  # 100 Hz frames + 1 kHz
    np.testing.assert_allclose(force.data["fx"], np.arange(20))
    np.testing.assert_allclose(force.data["fz"], 2 * np.arange(20))
    np.testing.assert_allclose(force.data["tx"], np.arange(20))       # N.mm -> N m
    np.testing.assert_allclose(force.data["tz"], -0.5)
    other = " | ".join(i.message for i in issues(data, IssueKind.OTHER))
    assert "Devices: 4 column(s) skipped" in other                    # CoP + EMG
    assert "Joints: 3 column(s) skipped" in other
    assert "Model Outputs: 3 column(s) skipped" in other               # the angles
    # Model Outputs joint centres in mm become markers
    mo = [s for s in data.streams if s.topic == "Model Outputs"]
    assert len(mo) == 1 and mo[0].data["marker"].tolist() == ["LHJC", "LHJC"]
    np.testing.assert_allclose(mo[0].data["x"], [0.1, 0.101])


def test_nexus_trajectories_markers_long_format_and_gaps(tmp_path: Path):
    data = parse(write(tmp_path, NEXUS.format(devices=nexus_devices())))
    segs = stream(data, StreamKind.POSITION)
    assert segs.body == "vehicle"  # the one pose body (Sub:Pelvis)
    mk = [s for s in data.streams if s.kind is StreamKind.MARKERS and s.topic == "Trajectories"]
    by_body = {s.body: s for s in mk}
    assert set(by_body) == {"vehicle", "unlabeled"}   # Sub follows its pose body
    sub = by_body["vehicle"].data
    assert sub["marker"].tolist() == ["LASI", "RASI", "LASI", "RASI"]
    np.testing.assert_allclose(sub["t"], [0, 0, 0.01, 0.01])
    np.testing.assert_allclose(sub["x"], [0.001, 0.004, 0.0015, np.nan])
    assert by_body["unlabeled"].data["marker"].tolist() == ["*7", "*7"]
    gaps = {i.message.split("'")[1]: i.count for i in issues(data, IssueKind.GAP)}
    assert gaps == {"RASI": 1, "*7": 1}


def test_devices_only_file_infers_camera_rate_from_sub_frames(tmp_path: Path):
    text = NEXUS.format(devices=nexus_devices()).split(",,,,,,,,,,,\nJoints")[0] + "\n"
    force = stream(parse(write(tmp_path, text)), StreamKind.FORCE)
    np.testing.assert_allclose(force.data["t"], np.arange(20) / 1000.0, atol=1e-12)


# ----------------------------------------------------------------- bad input
def test_empty_and_binary_files_are_parse_errors(tmp_path: Path):
    with pytest.raises(ParseError, match="empty"):
        parse(write(tmp_path, "", "empty.csv"))
    junk = tmp_path / "junk.csv"
    junk.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ParseError, match="binary"):
        parse(junk)
    assert not PARSER.sniff(junk)


@pytest.mark.parametrize("magic", [b"ULog\x01\x12\x35\x01" + bytes(8), b"\x89MCAP0\r\n"])
def test_ulog_or_mcap_named_csv_is_not_csv(tmp_path: Path, magic: bytes):
    p = tmp_path / "log.csv"
    p.write_bytes(magic + b"Objects\n100\n" + bytes(64))
    for name in ("vicon-csv", "motive-csv", "force-csv"):
        assert not PARSERS[name].sniff(p), name
    with pytest.raises(ParseError):
        parse(p)
    try:
        parser = detect(p)
    except ParseError:
        return
    assert parser.name not in ("vicon-csv", "motive-csv", "force-csv")


def test_structurally_broken_files_are_one_line_parse_errors(tmp_path: Path):
    no_frame = "Objects\n100\n,,a:a,,,,,\nFrame2,Sub Frame,RX\n"
    with pytest.raises(ParseError, match="no 'Frame,Sub Frame"):
        parse(write(tmp_path, no_frame, "a.csv"))
    bad_rate = tracker_text([[1, 0, 0, 0, 0, 0, 0, 0]], rate="fast")
    with pytest.raises(ParseError, match="rate 'fast'"):
        parse(write(tmp_path, bad_rate, "b.csv"))
    not_vicon = "Hello\n100\n,,a\nFrame,Sub Frame,X\n,,mm\n1,0,1\n"
    with pytest.raises(ParseError, match="not a Vicon section"):
        parse(write(tmp_path, not_vicon, "c.csv"))
    cut = "Objects\n100\n,,Global Angle a:a,,,,,\nFrame,Sub Frame,RX,RY,RZ,TX,TY,TZ\n"
    with pytest.raises(ParseError, match="units row") as err:
        parse(write(tmp_path, cut, "d.csv"))
    assert "\n" not in str(err.value)


def test_sniff_accepts_only_vicon_sections(tmp_path: Path):
    assert PARSER.sniff(write(tmp_path, tracker_text([[1, 0, 0, 0, 0, 0, 0, 0]]), "v.csv"))
    assert PARSER.sniff(write(tmp_path, "\n\nTrajectories,,,\n100,,,\n", "t.csv"))
    assert not PARSER.sniff(write(tmp_path, "time_s,force_g\n0,1\n", "f.csv"))
    assert not PARSER.sniff(write(tmp_path, "Format Version,1.23\n\n", "m.csv"))
    assert not PARSER.sniff(write(tmp_path, "Objects are here\nno rate\n", "x.csv"))
    assert detect(write(tmp_path, tracker_text([[1, 0, 0, 0, 0, 0, 0, 0]]), "w.csv")) \
        .name == "vicon-csv"


def test_extra_cells_quaternion_groups_units_and_no_sub_frame_column(tmp_path: Path):
    text = ("Objects\n100\n,,Global Angle a:a,,,,,,,\n"
            "Frame,Sub Frame,RW,RX,RY,RZ,TX,TY,TZ\n,,,,,,m,m,m\n"
            "1,0,0.7071068,0,0,0.7071068,1,2,3\n2,0,1,0,0,0,1,2,3,,,9\n\n")
    data = parse(write(tmp_path, text, "q.csv"))
    q = stream(data, StreamKind.ATTITUDE).data[["qw", "qx", "qy", "qz"]].to_numpy()
    assert same_rotation(q[0], q_axis_angle((0, 0, 1), math.pi / 2))
    extra = issues(data, IssueKind.OTHER)
    assert len(extra) == 1 and extra[0].count == 1 and "beyond the 9" in extra[0].message
    odd = tracker_text([[1, 0, 0.1, 0, 0, 1, 2, 3]], units=("grad", "furlong"))
    units = issues(parse(write(tmp_path, odd, "u.csv")), IssueKind.UNITS)
    assert len(units) == 2
    assert any("length unit 'furlong' unknown, assumed mm" in u.message for u in units)
    assert any("angle unit 'grad' unknown, assumed rad" in u.message for u in units)
    old = "Trajectories\n50\n,S:m1,,\nFrame,X,Y,Z\n,mm,mm,mm\n1,1,2,3\n2,4,5,6\n"
    mk = stream(parse(write(tmp_path, old, "o.csv")), StreamKind.MARKERS).data
    np.testing.assert_allclose(mk["t"], [0.0, 0.02])
    np.testing.assert_allclose(mk["z"], [0.003, 0.006])


def test_missing_units_row_keeps_the_first_data_row(tmp_path: Path):
    text = ("Objects\n100\n,,a:a,,,,,\nFrame,Sub Frame,RX,RY,RZ,TX,TY,TZ\n"
            "1,0,0,0,0,1,2,3\n2,0,0,0,0,4,5,6\n")
    data = parse(write(tmp_path, text))
    pos = stream(data, StreamKind.POSITION).data
    np.testing.assert_allclose(pos["x"], [0.001, 0.004])   # mm assumed
    assert any("no units row" in i.message for i in issues(data, IssueKind.UNITS))


def test_local_tracker_pose_is_flagged(tmp_path: Path):
    text = tracker_text([[1, 0, 0, 0, 0, 1, 2, 3]]).replace("Global Angle", "Local Angle")
    data = parse(write(tmp_path, text))
    assert stream(data, StreamKind.POSITION).body == "vehicle"
    assert any("parent-relative" in i.message for i in issues(data, IssueKind.OTHER))


def test_unclosed_quote_is_a_one_line_parse_error(tmp_path: Path):
    text = tracker_text([[1, 0, 0, 0, 0, 1, 2, 3]]).rstrip("\n") + '\n2,0,"0,0,0,1,2,3\n3,0,1\n'
    with pytest.raises(ParseError, match="line 6 unreadable") as err:
        parse(write(tmp_path, text))
    assert "\n" not in str(err.value) and "take.csv" in str(err.value)


# ----------------------------------------------------------------- combined plates, empty sections
COMBINED = """Devices
1000
,,Combined Force,,,Combined Moment,,,Combined CoP,,
Frame,Sub Frame,Fx,Fy,Fz,Mx,My,Mz,Cx,Cy,Cz
,,N,N,N,N.mm,N.mm,N.mm,mm,mm,mm
{rows}
"""


def test_nexus_combined_moment_goes_into_the_combined_force_torques(tmp_path: Path):
    rows = "\n".join(f"1,{k},{k},0,{-k},{1000 * k},{-2000 * k},500,1,2,3" for k in range(10))
    data = parse(write(tmp_path, COMBINED.format(rows=rows)))
    force = [s for s in data.streams if s.kind is StreamKind.FORCE]
    assert len(force) == 1 and force[0].body == "Combined"
    f = force[0].data
    np.testing.assert_allclose(f["fx"], np.arange(10))
    np.testing.assert_allclose(f["tx"], np.arange(10))          # N.mm -> N m
    np.testing.assert_allclose(f["ty"], -2 * np.arange(10))
    np.testing.assert_allclose(f["tz"], 0.5)
    other = [i.message for i in issues(data, IssueKind.OTHER)]
    assert any("Devices: 3 column(s) skipped" in m and "Combined Cx" in m for m in other)
    assert force[0].nominal_rate_hz == 1000.0


def test_moments_without_a_force_are_counted_as_skipped(tmp_path: Path):
    text = ("Devices\n1000\n,,Plate 2 - Moment,,\nFrame,Sub Frame,Mx,My,Mz\n,,N.mm,N.mm,N.mm\n"
            "1,0,1,2,3\n1,1,1,2,3\n")
    data = parse(write(tmp_path, text))
    assert not [s for s in data.streams if s.kind is StreamKind.FORCE]
    other = [i.message for i in issues(data, IssueKind.OTHER)]
    assert any("Devices: 3 column(s) skipped" in m for m in other), other


def test_an_all_empty_segments_section_is_one_warning_not_empty_streams(tmp_path: Path):
    subjects = [f"Sub:Seg{k}" for k in range(13)]
    names = ",,".join("," .join([s] + [""] * 5) for s in subjects)
    head = ("Segments\n100\n,," + names + "\nFrame,Sub Frame," + ",".join(
        ["RX,RY,RZ,TX,TY,TZ"] * 13) + "\n,," + ",".join(["deg,deg,deg,mm,mm,mm"] * 13) + "\n")
    rows = "".join(f"{f},0" + "," * 78 + "\n" for f in range(1, 449))
    traj = ("\nTrajectories\n100\n,,Sub:LASI,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n"
            + "".join(f"{f},0,1,2,3\n" for f in range(1, 449)))
    data = parse(write(tmp_path, head + rows + traj))
    assert not [s for s in data.streams if s.topic == "Segments"]
    empty = [i for i in issues(data, IssueKind.NO_DATA) if i.message.startswith("Segments")]
    assert len(empty) == 1 and empty[0].count == 78
    assert "every subject empty in all 448 rows (78 empty columns" in empty[0].message
    assert not [i for i in issues(data, IssueKind.GAP) if "Segments" in i.message]
    mk = [s for s in data.streams if s.kind is StreamKind.MARKERS]
    assert len(mk) == 1 and mk[0].samples == 448 and mk[0].nominal_rate_hz == 100.0


def test_nominal_rate_of_the_shared_tracker_export(shared_data: Path):
    data = parse(shared_data / "mocap" / "vicon_tracker_objects.csv")
    header_rate = float((shared_data / "mocap" / "vicon_tracker_objects.csv").read_text(
        encoding="utf-8", errors="replace").splitlines()[1].split(",")[0])
    for s in data.streams:
        assert s.nominal_rate_hz == header_rate
