"""The exception hierarchy: every class crosses a process boundary (pickle) intact."""

from __future__ import annotations

import pickle
from concurrent.futures import ProcessPoolExecutor

import pytest

from ductam_logs import errors
from ductam_logs.errors import DuctamError, ParseError


def _all_subclasses(cls: type[DuctamError]) -> list[type[DuctamError]]:
    out = [cls]
    for sub in cls.__subclasses__():
        out.extend(_all_subclasses(sub))
    return out


def test_the_loop_below_sees_the_whole_hierarchy() -> None:
    # errors.py also exports its text helpers (terminal_text, excerpt): only its classes here
    exported = {obj for obj in (getattr(errors, n) for n in errors.__all__)
                if isinstance(obj, type)}
    assert set(_all_subclasses(DuctamError)) == exported
    assert len(exported) == 9


@pytest.mark.parametrize("cls", _all_subclasses(DuctamError), ids=lambda c: c.__name__)
def test_every_error_round_trips_through_pickle(cls: type[DuctamError]) -> None:
    err = cls("/data/trial 1/trial.toml", "mass_kg = nan is not a finite number")
    err.note = "added later"  # type: ignore[attr-defined]
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is cls
    assert (back.where, back.reason, str(back)) == (err.where, err.reason, str(err))
    assert back.exit_code == err.exit_code
    assert back.note == "added later"  # type: ignore[attr-defined]


def _raise_parse_error(path: str) -> None:
    raise ParseError(path, "bad")


def test_an_error_raised_in_a_worker_process_arrives_as_itself() -> None:
    with ProcessPoolExecutor(max_workers=1) as pool:
        future = pool.submit(_raise_parse_error, "/x")
        with pytest.raises(ParseError) as got:
            future.result()
    assert (got.value.where, got.value.reason, str(got.value)) == ("/x", "bad", "/x: bad")
