"""Hostile text and unwritable outputs at the command line (issue 12 items 10 and 13).

Names and paths come from files: their control characters (ANSI/OSC escapes, NUL, newlines)
must never reach the terminal or a page raw, and an output the OS refuses is one error line.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import report_trials as rt

from ductam_logs.cli.main import main
from ductam_logs.errors import excerpt, terminal_text
from ductam_logs.model.trial import Mode

HOSTILE = "evil\x1b]0;owned\x07\x1b[2J\x00name\x9b31m"


def test_terminal_text_escapes_every_control_character() -> None:
    out = terminal_text("a\x1b[31mb\nc\rd\x00e\x9bf\tg\x7f")
    assert out == "a\\x1b[31mb\\nc\\rd\\x00e\\x9bf\\tg\\x7f"
    assert not any(ord(c) < 32 or 0x7F <= ord(c) <= 0x9F for c in out)
    assert terminal_text("plain ümlaut") == "plain ümlaut"
    assert len(excerpt("x" * 1000)) == 40
    assert excerpt("secret\nline2") == "secret\\nline2"


def test_path_with_a_newline_is_one_error_line(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "two\nlines\x1b[2J.ulg"
    assert main(["inspect", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert "\x1b" not in err and "two\\nlines\\x1b[2J" in err


def test_hostile_trial_name_is_escaped_in_terminal_and_pages(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    trial = rt.write_trial_dir(rt.figure8(Mode.DUCT, laps=1), tmp_path / "t")
    manifest = trial / "trial.toml"
    lines = manifest.read_text(encoding="utf-8").splitlines()
    lines = [f"name = {json.dumps(HOSTILE)}" if ln.startswith("name =") else ln for ln in lines]
    manifest.write_text("\n".join(lines) + "\n", encoding="utf-8")
    out = tmp_path / "out"
    assert main(["-v", "report", str(trial), "--out", str(out), "--format", "html"]) in (0, 1)
    assert main(["metrics", str(trial)]) == 0
    assert main(["inspect", str(trial)]) == 0
    assert main(["export", str(trial), "--to", "tum", "--out", str(tmp_path / "exp")]) == 0
    captured = capsys.readouterr()
    for stream in (captured.out, captured.err):
        assert not any(c in stream for c in "\x1b\x07\x00\x9b"), repr(stream[:300])
    assert "evil\\x1b]0;owned" in captured.out       # the metrics text names the trial, escaped
    assert any(ln.startswith("evil\\x1b]0;owned") and "file(s)" in ln    # export's summary
               for ln in captured.out.splitlines())
    pages = list(out.glob("*.html"))
    assert pages
    for page in pages:
        text = page.read_text(encoding="utf-8")
        assert not any(c in text for c in "\x1b\x07\x00\x9b")


@pytest.mark.parametrize("command", [
    ["simulate", "figure8", "--mode", "duct", "--duration", "1"],
    ["simulate", "figure8", "--mode", "duct", "--duration", "1", "--runs", "2"],
])
def test_unwritable_simulate_out_is_one_line_exit_2(
        command: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("a file where the output directory should be", encoding="utf-8")
    assert main([*command, "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err


def test_unwritable_demo_out_is_one_line_exit_2(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    assert main(["demo", "--out", str(blocker / "demo"), "--scenarios", "figure8"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
