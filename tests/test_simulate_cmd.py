"""``ductam-report simulate``: trial directories, batches and one-line errors (exit 2)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

import ductam_logs
from ductam_logs.cli.main import main


def test_one_trial_directory_that_loads_back(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "f8"
    rc = main(["simulate", "figure8", "--mode", "duct", "--seed", "4", "--duration", "2.5",
               "--out", str(out), "--formats", "ulog,csv"])
    assert rc == 0
    assert (out / "trial.toml").is_file() and (out / "flight.ulg").is_file()
    assert not (out / "onboard.mcap").exists()  # only the formats asked for
    assert str(out) in capsys.readouterr().out
    trial = ductam_logs.load(out)
    att = trial.frame("attitude")
    assert att is not None and len(att) > 100
    assert np.all(np.abs(att["pitch"].to_numpy()) < np.radians(10))


def test_runs_writes_one_trial_per_seed_and_a_summary(tmp_path: Path) -> None:
    rc = main(["-q", "simulate", "figure8", "--mode", "quad", "--seed", "7", "--runs", "2",
               "--duration", "2.0", "--out", str(tmp_path / "mc"), "--formats", "csv"])
    assert rc == 0
    dirs = sorted(p.name for p in (tmp_path / "mc").iterdir() if p.is_dir())
    assert dirs == ["figure8-quad-s7", "figure8-quad-s8"]
    with open(tmp_path / "mc" / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["seed"] for r in rows] == ["7", "8"]
    assert all(float(r["xy_rmse_m"]) > 0 for r in rows)


@pytest.mark.parametrize(("argv", "expected"), [
    (["simulate", "tango", "--mode", "duct"], "valid: figure8, force-rig"),
    (["simulate", "figure8", "--mode", "hover"], "valid: duct, quad"),
    (["simulate", "figure8", "--mode", "duct", "--formats", "ulog,pdf"],
     "valid: ulog, csv, mcap"),
    (["simulate", "figure8", "--mode", "duct", "--set", "warp_factor=9"],
     "warp_factor: unknown simulator parameter ("),
    (["simulate", "figure8", "--mode", "duct", "--set", "gust_force_std_n=-2"],
     "finite number >= 0"),
    (["simulate", "figure8", "--mode", "duct", "--runs", "0"], "must be >= 1"),
])
def test_bad_input_is_one_line_and_exit_2(argv: list[str], expected: str, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    rc = main([*argv, "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("error: ") and err.count("\n") == 1 and expected in err
    assert not (tmp_path / "x").exists()
