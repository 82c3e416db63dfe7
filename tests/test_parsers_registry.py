"""Conformance of every registered parser (the registry loop), and format detection."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from cli_inprocess import run_cli

from ductam_logs.errors import ParseError
from ductam_logs.parsers import PARSERS, ParseOptions, Parser, detect, get_parser

JUNK = bytes(range(256)) * 8


@pytest.mark.parametrize("name", list(PARSERS))
def test_parser_satisfies_protocol(name: str) -> None:
    parser = PARSERS[name]
    assert isinstance(parser, Parser)
    assert parser.name == name
    assert parser.description and "\n" not in parser.description
    assert parser.suffixes and all(s.startswith((".", "/")) for s in parser.suffixes)


@pytest.mark.parametrize("name", list(PARSERS))
@pytest.mark.parametrize("content", [b"", JUNK, b"hello,world\n1,2\n"], ids=["empty", "junk",
                                                                            "other-csv"])
def test_parser_rejects_what_is_not_its_format(name: str, content: bytes, tmp_path: Path) -> None:
    parser = PARSERS[name]
    for suffix in parser.suffixes:
        if suffix == "/":
            continue
        path = tmp_path / f"input{suffix}"
        path.write_bytes(content)
        assert parser.sniff(path) is False
        with pytest.raises(ParseError) as err:
            parser.parse(path, ParseOptions())
        assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_detect_errors_are_one_line(tmp_path: Path) -> None:
    empty = tmp_path / "e.ulg"
    empty.write_bytes(b"")
    with pytest.raises(ParseError, match="file is empty"):
        detect(empty)
    with pytest.raises(ParseError, match="no such file"):
        detect(tmp_path / "nope.csv")
    junk = tmp_path / "j.bin"
    junk.write_bytes(JUNK)
    with pytest.raises(ParseError, match="unrecognised format"):
        detect(junk)


EXPECTED_FORMAT = {
    "ulog/pyulog_sample.ulg": "ulog",
    "ulog/pyulog_sample_px4_events.ulg": "ulog",
    "ulog/pyulog_sample_appended_multiple.ulg": "ulog",
    "ulog/yuneec_position.ulg": "ulog",
    "bags/evo_nav2_turtlebot.mcap": "rosbag",
    "bags/robot_localization_test1.bag": "rosbag",
    "bags/rosbag2_cdr_test": "rosbag",
    "mocap/vicon_tracker_objects.csv": "vicon-csv",
    "mocap/vicon_nexus_trajectories.csv": "vicon-csv",
    "mocap/motive_v1.21_rigid_body.csv": "motive-csv",
}


@pytest.mark.parametrize("rel", sorted(EXPECTED_FORMAT))
def test_every_shared_file_is_detected_by_its_parser(rel: str, shared_data: Path) -> None:
    path = shared_data / rel
    assert detect(path).name == EXPECTED_FORMAT[rel]
    claimed = [n for n, p in PARSERS.items() if p.sniff(path)]
    assert claimed[0] == EXPECTED_FORMAT[rel], claimed


def test_shared_data_listing_is_complete(shared_data: Path) -> None:
    present = {str(p.relative_to(shared_data)) for sub in ("ulog", "bags", "mocap")
               for p in (shared_data / sub).iterdir()}
    assert present == set(EXPECTED_FORMAT)


def test_ulog_named_csv_is_read_as_ulog(shared_data: Path, tmp_path: Path) -> None:
    fake = tmp_path / "looks_like.csv"
    fake.write_bytes((shared_data / "ulog" / "pyulog_sample_appended_multiple.ulg").read_bytes())
    assert detect(fake).name == "ulog"


def test_cli_inspect_junk_exits_2_without_traceback(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    junk = tmp_path / "junk.ulg"
    junk.write_bytes(JUNK)
    proc = run_cli(capsys, "inspect", str(junk))      # main() in this process: a traceback
    # would be an exception here, failing the test
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert proc.stderr.startswith(f"error: {junk}: ")
    assert "Traceback" not in proc.stderr


def test_registry_is_read_only_and_in_detection_order() -> None:
    assert list(PARSERS) == ["ulog", "rosbag", "mcap", "vicon-csv", "motive-csv", "force-csv"]
    assert len(PARSERS) == 6 and "ulog" in PARSERS and "nope" not in PARSERS
    with pytest.raises(TypeError):
        PARSERS["ulog"] = PARSERS["rosbag"]  # type: ignore[index]
    with pytest.raises(ParseError, match="unknown format; known: ulog, rosbag"):
        get_parser("nope")


def test_loading_a_ulog_imports_no_other_parser_family(shared_data: Path) -> None:
    """The registry imports a parser's module when the entry is first read: detection stops
    at the ULog parser, so neither the ROS (rosbags, mcap) nor the CSV parsers are imported."""
    ulog = shared_data / "ulog" / "pyulog_sample_appended_multiple.ulg"
    code = ("import sys, ductam_logs; t = ductam_logs.load(sys.argv[1]); "
            "print(len(t.streams)); "
            "print(sorted(m for m in sys.modules if m.startswith(('ductam_logs.parsers.', "
            "'rosbags', 'mcap'))))")
    proc = subprocess.run([sys.executable, "-c", code, str(ulog)], capture_output=True,
                          text=True, check=True)
    count, modules = proc.stdout.splitlines()
    assert int(count) > 0
    assert "'ductam_logs.parsers.ulog.parser'" in modules
    for family in ("ductam_logs.parsers.ros", "ductam_logs.parsers.csv.", "rosbags", "mcap"):
        assert f"'{family}" not in modules, (family, modules)
