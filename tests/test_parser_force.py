"""Force-rig CSV parser (digital scale, thrust stand) on CSV text built here."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ductam_logs.errors import ParseError
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.trial import IssueKind, SourceData
from ductam_logs.parsers import PARSERS, detect
from ductam_logs.parsers.base import ParseOptions
from ductam_logs.parsers.csv.force import ForceCsvParser

PARSER = ForceCsvParser()
G0 = 9.80665  # standard gravity, m/s^2 (gram-force definition)


def write(tmp_path: Path, text: str, name: str = "rig.csv") -> Path:
    p = tmp_path / name
    p.write_bytes(text.encode("utf-8"))
    return p


def parse(path: Path, **kw: object) -> SourceData:
    return PARSER.parse(path, ParseOptions(**kw))  # type: ignore[arg-type]


def test_scale_grams_to_newtons_push_positive_pull_negative(tmp_path: Path):
    data = parse(write(tmp_path, "time_s,force_g\n0.0,0\n0.1,1372\n0.2,-439\n"))
    (s,) = data.streams
    assert s.kind is StreamKind.FORCE and s.body == "scale" and s.topic == "force_g"
    np.testing.assert_allclose(s.data["t"], [0.0, 0.1, 0.2])
    np.testing.assert_allclose(s.data["fx"], [0.0, 1.372 * G0, -0.439 * G0])
    assert s.data[["fy", "fz", "tx", "ty", "tz"]].isna().all().all()
    assert s.clock.source_clock == "csv_seconds"
    assert not data.issues


def test_tyto_stand_kgf_torque_extra_columns_any_order(tmp_path: Path):
    text = ("Motor Electrical Speed (RPM),Torque (N·m),Time (s),ESC signal (µs),Thrust (kgf),"
            "Voltage (V)\r\n"
            "1000,0.01,10.0,1100,0.5,24.1\r\n"
            "2000,-0.02,10.5,1900,-0.439,24.0\r\n")
    data = parse(write(tmp_path, text))
    (s,) = data.streams
    assert s.body == "stand" and s.topic == "Thrust (kgf)"
    np.testing.assert_allclose(s.data["t"], [0.0, 0.5])            # minus the first time
    assert s.clock.offset_s == pytest.approx(-10.0)
    np.testing.assert_allclose(s.data["fx"], [0.5 * G0, -0.439 * G0])
    np.testing.assert_allclose(s.data["tx"], [0.01, -0.02])
    assert "Voltage (V)" in data.info.details["ignored_columns"]


@pytest.mark.parametrize(("header", "value", "newtons", "t_scale"), [
    ("Time (s),Thrust (N)", 3.0, 3.0, 1.0),
    ("Time (s),Thrust (gf)", 1367.0, 1.367 * G0, 1.0),
    ("time_s,force_N", -4.3, -4.3, 1.0),
    ("time_ms,force_g", 100.0, 0.1 * G0, 1e-3),
    ("Time (ms),Thrust (kgf)", 1.0, G0, 1e-3),
])
def test_units_from_header(tmp_path: Path, header: str, value: float, newtons: float,
                           t_scale: float):
    data = parse(write(tmp_path, f"{header}\n0,0\n250,{value}\n"))
    s = data.streams[0]
    np.testing.assert_allclose(s.data["fx"], [0.0, newtons])
    np.testing.assert_allclose(s.data["t"], [0.0, 250 * t_scale])


def test_rig_body_option_and_clock_offset(tmp_path: Path):
    path = write(tmp_path, "time_s,force_g\n5.0,1\n5.5,2\n")
    data = parse(path, bodies={"rig": "wall"}, clock_offset_s=1.0)
    s = data.streams[0]
    assert s.body == "wall"
    np.testing.assert_allclose(s.data["t"], [6.0, 6.5])


def test_semicolon_and_decimal_comma(tmp_path: Path):
    s = parse(write(tmp_path, "time_s;force_g\n0,5;1000,5\n1,0;-10\n")).streams[0]
    np.testing.assert_allclose(s.data["t"], [0.0, 0.5])
    np.testing.assert_allclose(s.data["fx"], [1.0005 * G0, -0.01 * G0])


def test_garbage_missing_time_gaps_and_backwards_time(tmp_path: Path):
    text = "time_s,force_g\n0.0,1\n0.2,abc\n,5\n0.1,\n0.3,2\n"
    data = parse(write(tmp_path, text))
    s = data.streams[0]
    np.testing.assert_allclose(s.data["t"], [0.0, 0.1, 0.2, 0.3])
    np.testing.assert_allclose(s.data["fx"], [G0 / 1000, np.nan, np.nan, 2 * G0 / 1000])
    by_kind = {i.kind: i for i in data.issues}
    assert by_kind[IssueKind.CORRUPTION].count == 1
    assert "line 3" in by_kind[IssueKind.CORRUPTION].message
    assert by_kind[IssueKind.SAMPLES_LOST].count == 1
    assert by_kind[IssueKind.GAP].count == 2
    assert IssueKind.NON_MONOTONIC in by_kind


def test_bad_input_is_one_line_parse_error(tmp_path: Path):
    with pytest.raises(ParseError, match="empty"):
        parse(write(tmp_path, "", "e.csv"))
    with pytest.raises(ParseError, match="no time column") as err:
        parse(write(tmp_path, "a,b\n1,2\n", "x.csv"))
    assert "\n" not in str(err.value)
    junk = tmp_path / "junk.csv"
    junk.write_bytes(b"\x00\x01\x02time_s,force_g\n" * 10)
    with pytest.raises(ParseError, match="binary"):
        parse(junk)
    header_only = parse(write(tmp_path, "time_s,force_g\n", "h.csv"))
    assert header_only.streams[0].samples == 0
    assert any(i.kind is IssueKind.NO_DATA for i in header_only.issues)


def test_sniff_recognises_only_force_headers(tmp_path: Path):
    assert PARSER.sniff(write(tmp_path, "time_s,force_g\n0,1\n", "a.csv"))
    assert PARSER.sniff(write(tmp_path, "Time (s),ESC signal (µs),Thrust (kgf)\n", "b.csv"))
    for text in ("Objects\n100\n", "Format Version,1.21\n", "a,b\n1,2\n", "time_s,speed\n",
                 "Trajectories,,\n100,,\n"):
        assert not PARSER.sniff(write(tmp_path, text, "c.csv")), text
    p = tmp_path / "fake.csv"
    p.write_bytes(b"ULog\x01\x12\x35\x01" + bytes(8) + b"time_s,force_g\n")
    assert not PARSER.sniff(p)
    assert detect(write(tmp_path, "time_s,force_g\n0,1\n", "d.csv")).name == "force-csv"
    assert not PARSERS["vicon-csv"].sniff(write(tmp_path, "time_s,force_g\n0,1\n", "e.csv"))


def test_utf16_and_cp1252_text_are_read(tmp_path: Path):
    text = "Time (s),ESC signal (µs),Thrust (kgf)\r\n0,1000,0.5\r\n1,1100,1.0\r\n"
    for enc in ("utf-16", "cp1252"):
        p = tmp_path / f"{enc}.csv"
        p.write_bytes(text.encode(enc))
        assert PARSER.sniff(p), enc
        s = parse(p).streams[0]
        np.testing.assert_allclose(s.data["fx"], [0.5 * G0, G0])
