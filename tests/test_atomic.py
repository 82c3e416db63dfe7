"""ductam_logs.atomic: the one atomic writer; a failed write leaves no temporary file behind."""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd
import pytest

from ductam_logs.atomic import atomic_dir, write_atomic, write_bytes_atomic, write_text_atomic
from ductam_logs.errors import OutputError, ReportError, SimError
from ductam_logs.model import Clock, SourceInfo, Stream, StreamKind, Trial, TrialMeta, make_frame
from ductam_logs.model.storage import read_parquet, write_parquet
from ductam_logs.sim.writers import _files as sim_files


def _leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.endswith(".tmp"))


def test_write_replaces_the_target_and_leaves_nothing_else(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "a.txt"
    assert write_text_atomic(target, "one\n") == target
    write_text_atomic(target, "two\n")
    assert target.read_text() == "two\n"
    assert os.listdir(target.parent) == ["a.txt"]
    assert (target.stat().st_mode & 0o777) == 0o644


def test_a_raising_callback_leaves_no_temp_file_and_the_old_file(tmp_path: Path) -> None:
    target = tmp_path / "report.html"
    write_text_atomic(target, "old")

    def half_then_fail(tmp: Path) -> None:
        tmp.write_text("half")
        raise RuntimeError("renderer bug")

    with pytest.raises(RuntimeError, match="renderer bug"):      # not disguised as an OSError
        write_atomic(target, half_then_fail)
    assert target.read_text() == "old"
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("error", [OutputError, ReportError, SimError])
def test_an_os_error_becomes_the_callers_error_naming_the_target(tmp_path: Path,
                                                                 error: type) -> None:
    target = tmp_path / "x.bin"

    def disk_full(tmp: Path) -> None:
        tmp.write_bytes(b"partial")
        raise OSError(28, "No space left on device")

    with pytest.raises(error) as err:
        write_atomic(target, disk_full, error)
    assert str(err.value) == f"{target}: cannot write output: No space left on device"
    assert not target.exists() and _leftovers(tmp_path) == []


def test_a_parent_that_is_a_file_is_the_project_error(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputError, match="cannot create output"):
        write_bytes_atomic(tmp_path / "file" / "x.bin", b"1")
    with pytest.raises(SimError, match="cannot create output"):       # the simulator's own error
        sim_files.write_text_atomic(tmp_path / "file" / "trial.toml", "x")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_a_read_only_directory_is_the_project_error(tmp_path: Path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(OutputError, match="Permission denied"):
            write_text_atomic(ro / "a.txt", "x")
    finally:
        ro.chmod(0o755)
    assert os.listdir(ro) == []


def test_atomic_dir_replaces_a_directory_or_leaves_it(tmp_path: Path) -> None:
    target = tmp_path / "truth"
    with atomic_dir(target) as tmp:
        (tmp / "a").write_text("1")
    with atomic_dir(target) as tmp:
        (tmp / "b").write_text("2")
    assert os.listdir(target) == ["b"]
    with pytest.raises(KeyError), atomic_dir(target) as tmp:
        (tmp / "c").write_text("3")
        raise KeyError("boom")
    assert os.listdir(target) == ["b"]
    assert _leftovers(tmp_path) == []


def _trial() -> Trial:
    t = [0.0, 0.1]
    pos = Stream(StreamKind.POSITION, "vehicle",
                 make_frame(StreamKind.POSITION, t, {"x": [1.0, 2.0], "y": [0.0, 0.0],
                                                     "z": [0.5, 0.5]}), "fcu")
    return Trial(TrialMeta("t", seed=3), (SourceInfo("fcu", "f.ulg", "ulog", clock=Clock("x")),),
                 (pos,))


def test_storage_write_failure_leaves_no_temp_file(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "t"
    write_parquet(_trial(), out)
    before = sorted(os.listdir(out))

    def fail(self: pd.DataFrame, path: object, **kwargs: object) -> None:
        Path(str(path)).write_bytes(b"PAR1 partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pd.DataFrame, "to_parquet", fail)
    with pytest.raises(SimError, match="No space left"):
        write_parquet(_trial(), out, error=SimError)
    monkeypatch.undo()
    assert sorted(os.listdir(out)) == before                # no .tmp, old files intact
    assert read_parquet(out).meta.seed == 3
