"""ULog reading: junk after the magic is bounded in time, other threads' output is kept
(issue 12 items 5 and 14; since issue 13 our reader resynchronises over junk in blocks)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from ductam_logs.model.trial import IssueKind
from ductam_logs.parsers.loader import load
from ductam_logs.parsers.ulog.reader import read_ulog_bytes
from ductam_logs.parsers.ulog.records import Skipped
from ductam_logs.parsers.ulog.wire import HEADER_BYTES, ULOG_MAGIC


def test_zeros_after_the_magic_are_reported_not_crawled(tmp_path: Path) -> None:
    path = tmp_path / "zeros.ulg"
    path.write_bytes(ULOG_MAGIC + b"\x01" + bytes(8) + bytes(3_000_000))
    t0 = time.process_time()
    log = read_ulog_bytes(path.read_bytes())
    assert time.process_time() - t0 < 5.0  # screened in blocks (about 0.1 s here)
    assert log.skipped == (Skipped(HEADER_BYTES, 3_000_000, zeros=True, to_end=True),)
    trial = load(path)
    corrupt = [i for i in trial.issues if i.kind is IssueKind.CORRUPTION]
    assert any("holding no valid message: 3000000 bytes from byte 16 to the end of the file "
               "(all zeros)" in i.message for i in corrupt)


def test_real_logs_have_well_formed_definitions(shared_data: Path) -> None:
    for path in sorted((shared_data / "ulog").glob("*.ulg")):
        log = read_ulog_bytes(path.read_bytes(), [])
        assert log.skipped == () and log.bad_messages == 0, path


def test_output_of_other_threads_during_a_ulog_load_is_kept(
        shared_data: Path, capsys: pytest.CaptureFixture[str]) -> None:
    done = threading.Event()
    printed = [0]

    def chatter() -> None:
        while not done.is_set():
            print(f"other thread line {printed[0]}")
            printed[0] += 1
            time.sleep(0.002)

    thread = threading.Thread(target=chatter)
    thread.start()
    try:
        for _ in range(3):
            load(shared_data / "ulog" / "yuneec_position.ulg")
    finally:
        done.set()
        thread.join(timeout=30)
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("other thread")]
    assert printed[0] > 0 and len(lines) == printed[0]
