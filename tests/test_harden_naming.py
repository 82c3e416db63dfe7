"""Output names never collide (issue 12 item 7): one rule, reports/names.py."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import report_trials as rt

from ductam_logs.campaign import discover
from ductam_logs.cli.main import main
from ductam_logs.model.trial import Mode
from ductam_logs.reports.names import unique_stems


def test_unique_stems_rule() -> None:
    assert unique_stems(["x", "x", "x-2"]) == ["x", "x-3", "x-2"]
    assert unique_stems(["index", "Index", "compare-a-vs-b", "a", "b"]) == [
        "index-trial", "Index-trial-2", "compare-a-vs-b-trial", "a", "b"]
    assert unique_stems(["A", "a"]) == ["A", "a-2"]        # case-insensitive file systems
    assert unique_stems(["../etc", ""]) == ["etc", "trial"]
    names = ["x"] * 5 + ["x-2", "x-3"]
    stems = unique_stems(names)
    assert len({s.lower() for s in stems}) == len(names)


def test_campaign_keys_avoid_the_index_and_comparison_pages(tmp_path: Path) -> None:
    for name in ("index", "compare-a-vs-b", "a", "b", "metrics"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "trial.toml").write_text(f'name = "{name}"\n', encoding="utf-8")
    keys = [t.key for t in discover(tmp_path)]
    assert keys == ["a", "b", "compare-a-vs-b-trial", "index-trial", "metrics-trial"]


def _named(trial: Path, name: str) -> Path:
    manifest = trial / "trial.toml"
    lines = manifest.read_text(encoding="utf-8").splitlines()
    lines = [f"name = {json.dumps(name)}" if ln.startswith("name =") else ln for ln in lines]
    manifest.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return trial


def test_report_of_x_x_x2_writes_three_distinct_pages(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    trials = [_named(rt.write_trial_dir(rt.figure8(Mode.DUCT, laps=1, offset_m=0.01 * i),
                                        tmp_path / f"t{i}"), n)
              for i, n in enumerate(["x", "x", "x-2"])]
    out = tmp_path / "out"
    assert main(["-q", "report", *map(str, trials), "--out", str(out), "--format", "html"]) \
        in (0, 1)
    printed = capsys.readouterr().out.split()
    assert len(printed) == len(set(printed)) == 3
    assert sorted(p.name for p in out.glob("*.html")) == ["x-2.html", "x-3.html", "x.html"]
