"""Sources confined to the trial directory; sources outside it hashed (issue 12 items 3, 4)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import report_trials as rt

from ductam_logs.campaign import CampaignOptions, discover, input_hash, run_campaign
from ductam_logs.cli.main import main
from ductam_logs.errors import ParseError
from ductam_logs.model.trial import Mode
from ductam_logs.parsers.loader import load

SECRET = "root:$6$very-secret-hash-that-must-not-leak:19000:0:99999:7:::"


def _manifest(directory: Path, source: str, fmt: str = "force-csv") -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "trial.toml").write_text(
        f'name = "t"\ntask = "figure8"\n[[sources]]\npath = "{source}"\nformat = "{fmt}"\n',
        encoding="utf-8")
    return directory


def _secret(tmp_path: Path) -> Path:
    secret = tmp_path / "etc" / "shadow"
    secret.parent.mkdir()
    secret.write_text(SECRET + "\nline two\n", encoding="utf-8")
    return secret


@pytest.mark.parametrize("how", ["dotdot", "absolute", "symlink"])
def test_a_source_outside_the_trial_is_refused_without_reading_it(
        tmp_path: Path, how: str, capsys: pytest.CaptureFixture[str]) -> None:
    secret = _secret(tmp_path)
    trial = tmp_path / "lab" / "t"
    if how == "dotdot":
        _manifest(trial, "../../etc/shadow")
    elif how == "absolute":
        _manifest(trial, str(secret))
    else:
        _manifest(trial, "rig.csv")
        os.symlink(secret, trial / "rig.csv")
    with pytest.raises(ParseError, match="outside the trial directory"):
        load(trial)
    out = tmp_path / "out"
    assert main(["inspect", str(trial)]) == 2
    assert main(["campaign", str(tmp_path / "lab"), "--out", str(out), "--format", "html"]) == 2
    captured = capsys.readouterr()
    assert "outside the trial directory" in captured.err and "--allow-root" in captured.err
    everything = captured.out + captured.err + "".join(
        p.read_text(encoding="utf-8", errors="replace") for p in out.iterdir() if p.is_file())
    assert "very-secret" not in everything


def test_an_allowed_root_is_read_and_its_file_is_quoted_at_most_briefly(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    secret = _secret(tmp_path)
    trial = _manifest(tmp_path / "lab" / "t", str(secret))
    with pytest.raises(ParseError) as info:
        load(trial, allow_roots=[secret.parent])
    assert "outside" not in str(info.value)          # read, failed to parse as a force CSV
    assert "very-secret-hash-that-must-not-leak" not in str(info.value)
    assert main(["inspect", "--allow-root", str(secret.parent), str(trial)]) == 2
    assert "very-secret-hash-that-must-not-leak" not in capsys.readouterr().err


def test_a_source_outside_the_trial_is_in_the_hash(tmp_path: Path) -> None:
    store = tmp_path / "store"
    rt.write_trial_dir(rt.figure8(Mode.DUCT, laps=1), store)
    lab = tmp_path / "lab"
    trial = _manifest(lab / "t", str(store / "flight.ulg"), fmt="ulog")
    found = discover(lab)
    assert store / "flight.ulg" in found[0].files
    before = input_hash(found[0], ("html",))
    opts = CampaignOptions(tmp_path / "out", ("html",), compare=False, allow_roots=(store,))
    first = run_campaign(lab, opts)
    assert first.outcomes[0].ok, first.outcomes[0].error
    (store / "flight.ulg").write_bytes(b"ULog\x01\x12\x35garbage")
    assert input_hash(discover(lab)[0], ("html",)) != before
    second = run_campaign(lab, opts)
    assert second.redone == 1 and not second.outcomes[0].ok
    assert trial.is_dir()


def test_export_and_calibrate_follow_the_same_rule(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    store = tmp_path / "store"
    rt.write_trial_dir(rt.figure8(Mode.DUCT, laps=1), store)
    trial = _manifest(tmp_path / "lab" / "t", str(store / "flight.ulg"), fmt="ulog")
    exp, params = tmp_path / "exp", tmp_path / "params.toml"
    assert main(["export", str(trial), "--to", "tum", "--out", str(exp)]) == 2
    assert main(["calibrate", str(trial), "--out", str(params)]) == 2
    err = capsys.readouterr().err
    assert err.count("outside the trial directory") == 2 and "--allow-root" in err
    assert not params.exists() and not any(exp.glob("*.tum"))
    # allowed: export reads the source and writes its files; calibrate gets past the rule
    assert main(["export", str(trial), "--to", "tum", "--out", str(exp),
                 "--allow-root", str(store)]) == 0
    assert any(exp.glob("*.tum"))
    main(["calibrate", str(trial), "--out", str(params), "--allow-root", str(store)])
    assert "outside the trial directory" not in capsys.readouterr().err
