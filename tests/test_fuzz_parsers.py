"""Property-based fuzzing of every parser's entry point (issue 12, "Beyond").

Real sample files (../shared/data) and files the project writes itself (the sim writers) are
mutated (truncated, bit-flipped, junk inserted, byte ranges deleted, duplicated and swapped,
i.e. sections reordered) and loaded, with the parser named and with detection. The only
allowed outcomes are a Trial (its damage in ``trial.issues``) or the project's own error
(:class:`~ductam_logs.errors.DuctamError`); anything else, or a load slower than
:data:`STALL_S`, fails.

Bounded in CI: ``DUCTAM_FUZZ_EXAMPLES`` examples per file (default 6, derandomized, so a run
is reproducible). A longer, random run::

    DUCTAM_FUZZ_EXAMPLES=500 python -m pytest -q tests/test_fuzz_parsers.py
"""

from __future__ import annotations

import os
import shutil
import signal
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest
import report_trials as rt

from ductam_logs.errors import DuctamError
from ductam_logs.model.trial import Mode, Trial
from ductam_logs.parsers.loader import load

if TYPE_CHECKING:
    from hypothesis import strategies as st

EXAMPLES = int(os.environ.get("DUCTAM_FUZZ_EXAMPLES", "6"))
#: A load slower than this (s) counts as a hang (a bound far above any honest parse here).
STALL_S = 120


def _fuzz_settings() -> Any:
    """Hypothesis' settings for every fuzz test. Hypothesis is imported here, when a fuzz test
    runs, not at collection: its import (~1.2 s CPU) was paid by every xdist worker."""
    from hypothesis import HealthCheck, settings

    return settings(max_examples=EXAMPLES, deadline=None, database=None,
                    derandomize="DUCTAM_FUZZ_EXAMPLES" not in os.environ,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture])

#: (sample under ../shared/data, format name, file to mutate inside a bag directory or "").
SHARED = [
    ("ulog/pyulog_sample_appended_multiple.ulg", "ulog", ""),
    ("mocap/vicon_tracker_objects.csv", "vicon-csv", ""),
    ("mocap/motive_v1.21_rigid_body.csv", "motive-csv", ""),
    ("bags/robot_localization_test1.bag", "rosbag", ""),
    ("bags/evo_nav2_turtlebot.mcap", "rosbag", ""),
    ("bags/rosbag2_cdr_test", "rosbag", "cdr_test_0.mcap"),
]
#: Files the project writes: (file name in a written trial directory, format name).
OWN = [("flight.ulg", "ulog"), ("mocap.csv", "vicon-csv"), ("onboard.mcap", "rosbag"),
       ("rig_force.csv", "force-csv")]


class Stalled(BaseException):
    """Raised by the alarm: not an Exception, so no parser's handler can swallow it."""


@contextmanager
def _bounded(seconds: int) -> Iterator[None]:
    def alarm(signum: int, frame: object) -> None:
        raise Stalled(f"load took more than {seconds} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _span(n: int) -> st.SearchStrategy[tuple[int, int]]:
    from hypothesis import strategies as st

    return st.tuples(st.integers(0, max(n - 1, 0)), st.integers(1, max(1, min(n, 4096))))


def _mutations(draw: st.DrawFn, size: int) -> list[tuple[str, tuple[object, ...]]]:
    """1 to 3 edits of a ``size``-byte file (the body of :func:`mutations`)."""
    from hypothesis import strategies as st

    ops: list[tuple[str, tuple[object, ...]]] = []
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["truncate", "flip", "junk", "delete", "duplicate",
                                     "swap"]))
        if kind == "truncate":
            ops.append((kind, (draw(st.integers(0, max(size - 1, 0))),)))
        elif kind == "flip":
            ops.append((kind, tuple(draw(st.lists(st.tuples(st.integers(0, max(size - 1, 0)),
                                                            st.integers(0, 7)),
                                                  min_size=1, max_size=16)))))
        elif kind == "junk":
            ops.append((kind, (draw(st.integers(0, size)),
                               draw(st.binary(min_size=1, max_size=512)))))
        else:
            ops.append((kind, (draw(_span(size)), draw(_span(size)))))
    return ops


def mutations(size: int) -> st.SearchStrategy[list[tuple[str, tuple[object, ...]]]]:
    """The strategy of 1 to 3 edits of a ``size``-byte file."""
    from hypothesis import strategies as st

    return st.composite(_mutations)(size)


def mutate(data: bytes, ops: list[tuple[str, tuple[object, ...]]]) -> bytes:
    buf = bytearray(data)
    for kind, args in ops:
        n = len(buf)
        if n == 0:
            break
        if kind == "truncate":
            del buf[int(args[0]) % n:]  # type: ignore[call-overload]
        elif kind == "flip":
            for pos, bit in args:  # type: ignore[misc]
                buf[pos % n] ^= 1 << bit
        elif kind == "junk":
            pos, junk = args
            buf[int(pos) % (n + 1):int(pos) % (n + 1)] = junk  # type: ignore[call-overload, index]
        else:
            (a, la), (b, lb) = args  # type: ignore[misc]
            a, b = a % n, b % n
            first, second = bytes(buf[a:a + la]), bytes(buf[b:b + lb])
            if kind == "delete":
                del buf[a:a + la]
            elif kind == "duplicate":
                buf[b:b] = first
            elif a + la <= b:      # swap two ranges: sections in another order
                buf[a:b + lb] = second + bytes(buf[a + la:b]) + first
            elif b + lb <= a:
                buf[b:a + la] = first + bytes(buf[b + lb:a]) + second
    return bytes(buf)


def _check(path: Path, fmt: str) -> None:
    for chosen in (fmt, None):
        try:
            with _bounded(STALL_S):
                trial = load(path, format=chosen)
        except DuctamError:
            continue
        assert isinstance(trial, Trial)
        for issue in trial.issues:
            assert isinstance(issue.message, str)


@pytest.fixture(scope="module")
def own_files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("own")
    rt.write_trial_dir(rt.cart(Mode.DUCT), root / "cart", formats=("ulog", "csv", "mcap"))
    rt.write_trial_dir(rt.rig(), root / "rig", formats=("ulog", "csv"))
    for f in (root / "rig").iterdir():
        if f.name == "rig_force.csv":
            shutil.copy(f, root / "cart" / f.name)
    return root / "cart"


def _fuzz_file(original: Path, fmt: str, inner: str) -> None:
    data = (original / inner if inner else original).read_bytes()

    from hypothesis import given

    FUZZ = _fuzz_settings()  # named as before: the decorator line is part of the examples' seed

    @FUZZ
    @given(ops=mutations(len(data)))
    def run(ops: list[tuple[str, tuple[object, ...]]]) -> None:
        with tempfile.TemporaryDirectory() as tmp:
            if inner:
                target_dir = Path(tmp) / original.name
                shutil.copytree(original, target_dir)
                (target_dir / inner).chmod(0o644)
                (target_dir / inner).write_bytes(mutate(data, ops))
                _check(target_dir, fmt)
            else:
                target = Path(tmp) / original.name
                target.write_bytes(mutate(data, ops))
                _check(target, fmt)

    run()


@pytest.mark.parametrize(("sample", "fmt", "inner"), SHARED, ids=[s[0] for s in SHARED])
def test_mutated_real_samples_give_a_trial_or_our_error(shared_data: Path, sample: str,
                                                        fmt: str, inner: str) -> None:
    _fuzz_file(shared_data / sample, fmt, inner)


@pytest.mark.parametrize(("name", "fmt"), OWN, ids=[o[0] for o in OWN])
def test_mutated_own_files_give_a_trial_or_our_error(own_files: Path, name: str,
                                                     fmt: str) -> None:
    _fuzz_file(own_files / name, fmt, "")


def test_mutate_is_what_it_says() -> None:
    data = bytes(range(10))
    assert mutate(data, [("truncate", (4,))]) == data[:4]
    assert mutate(data, [("flip", ((0, 0), (1, 1)))]) == b"\x01\x03" + data[2:]
    assert mutate(data, [("junk", (2, b"xy"))]) == data[:2] + b"xy" + data[2:]
    assert mutate(data, [("swap", ((0, 2), (5, 3)))]) == \
        data[5:8] + data[2:5] + data[0:2] + data[8:]
