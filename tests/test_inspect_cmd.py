"""`ductam-report inspect`: text and JSON on real files, exit codes on bad input.

The first test runs the command as a user does (``python -m ductam_logs.cli.main``, a
subprocess); the others call the same ``main`` in this process (tests/cli_inprocess.py: exit
code, stdout and stderr as the subprocess gave them, without a Python start-up each)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from cli_inprocess import run_cli

Cap = pytest.CaptureFixture[str]
CLI = [sys.executable, "-m", "ductam_logs.cli.main"]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, check=False)


def test_json_shape_and_counts(shared_data: Path) -> None:
    ulog = shared_data / "ulog" / "pyulog_sample.ulg"
    tracker = shared_data / "mocap" / "vicon_tracker_objects.csv"
    proc = _run("inspect", str(ulog), str(tracker), "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert [s["format"] for s in doc["sources"]] == ["ulog", "vicon-csv"]
    for src in doc["sources"]:
        assert {"path", "format", "streams", "warnings"} <= set(src)
        for st in src["streams"]:
            assert {"name", "body", "samples", "t_start_s", "t_end_s", "rate_hz"} <= set(st)
    ulog_streams = {st["name"]: st for st in doc["sources"][0]["streams"]}
    assert ulog_streams["position"]["samples"] == 678
    assert ulog_streams["attitude"]["samples"] == 6461
    dropouts = [w for w in doc["sources"][0]["warnings"] if w["kind"] == "dropout"]
    assert len(dropouts) == 3  # and one of 0 ms, which is no warning
    pos = next(st for st in doc["sources"][1]["streams"] if st["name"] == "position")
    assert (pos["samples"], pos["rate_hz"], pos["body"]) == (547, pytest.approx(100.0),
                                                            "vehicle")
    assert pos["t_end_s"] == pytest.approx(5.46)


def test_one_unreadable_path_exits_2_and_keeps_the_others(shared_data: Path, tmp_path: Path,
                                                          capsys: Cap) -> None:
    bad = tmp_path / "broken.csv"
    bad.write_text("")
    good = shared_data / "mocap" / "motive_v1.21_rigid_body.csv"
    proc = run_cli(capsys, "inspect", str(good), str(bad))
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"error: {bad}: file is empty"
    assert "motive-csv" in proc.stdout and "Traceback" not in proc.stderr


def test_text_output_lists_streams_and_warnings(shared_data: Path, capsys: Cap) -> None:
    proc = run_cli(capsys, "inspect",
                   str(shared_data / "mocap" / "vicon_nexus_trajectories.csv"))
    assert proc.returncode == 0
    assert "markers" in proc.stdout and "warning: gap:" in proc.stdout


def test_json_rates_parameters_and_segments(shared_data: Path, capsys: Cap) -> None:
    import numpy as np
    import pyulog

    ulog = shared_data / "ulog" / "pyulog_sample.ulg"
    tracker = shared_data / "mocap" / "vicon_tracker_objects.csv"
    proc = run_cli(capsys, "inspect", str(ulog), str(tracker), "--json")
    assert proc.returncode == 0, proc.stderr
    src, vicon = json.loads(proc.stdout)["sources"]
    ref = pyulog.ULog(str(ulog), ["vehicle_attitude", "vehicle_status"])
    t = ref.get_dataset("vehicle_attitude").data["timestamp"].astype(np.float64) * 1e-6
    att = next(s for s in src["streams"] if s["name"] == "attitude")
    # no nominal rate in a ULog: rate_hz is the mean rate
    assert att["rate_from"] == "mean"
    assert att["rate_hz"] == att["mean_rate_hz"] == pytest.approx(
        (np.unique(t).size - 1) / (t[-1] - t[0]), abs=1e-3)
    params = src["parameters"]
    assert params["count"] == len(ref.initial_parameters)
    assert [c["name"] for c in params["changed"]] == ["COM_AUTOS_PAR"] * 4
    assert all(set(c) == {"name", "t_s", "value"} for c in params["changed"])
    kinds = {i["kind"] for i in src["segments"]["intervals"]}
    assert kinds == {"arming", "flight_mode"}
    pos = next(s for s in vicon["streams"] if s["name"] == "position")
    assert (pos["rate_hz"], pos["rate_from"]) == (100.0, "nominal")
    assert vicon["parameters"] is None


def test_empty_directory_says_no_log_files(tmp_path: Path, capsys: Cap) -> None:
    empty = tmp_path / "nothing"
    (empty / "sub").mkdir(parents=True)
    proc = run_cli(capsys, "inspect", str(empty))
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"error: {empty}: no log files in {empty}"


def test_text_shows_segments_parameters_and_the_idle_ducts(shared_data: Path,
                                                           capsys: Cap) -> None:
    proc = run_cli(capsys, "inspect",
                   str(shared_data / "ulog" / "pyulog_sample_px4_events.ulg"))
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "arming: disarmed" in out and "armed 14.94 .. 30.14" in out
    assert "flight_mode: AUTO_LOITER" in out
    assert "parameters: 875 (62 differ from their logged default)" in out
    assert "info: ESC 5 (rpm5), ESC 6 (rpm6) read 0 rpm" in out
    assert "reads 0 in every message" not in out


def test_text_names_the_topic_of_streams_that_share_kind_and_body(
        shared_data: Path, capsys: Cap) -> None:
    proc = run_cli(capsys, "inspect", str(shared_data / "mocap" / "motive_v1.21_rigid_body.csv"),
                   str(shared_data / "bags" / "evo_nav2_turtlebot.mcap"))
    assert proc.returncode == 0, proc.stderr
    labels = [line.split("  ")[1].strip() for line in proc.stdout.splitlines()
              if line.startswith("  ") and " samples " in line]
    assert "markers (vehicle, Rigid Body Marker)" in labels
    assert "markers (vehicle, Marker)" in labels
    # /odom and the TF frame odom are distinct bodies (docs/ros_bags.md, bodies rule 6)
    assert "position (odom)" in labels and "position (tf:odom)" in labels
    assert "position (vehicle)" in labels  # a unique stream keeps the short label
