"""The typed front door: ``ductam_logs.load(path, *, format=, options=, allow_roots=) -> Trial``."""

from __future__ import annotations

import inspect
import typing
from pathlib import Path

import pytest

import ductam_logs
from ductam_logs.errors import ParseError
from ductam_logs.model import Trial, VehicleParams
from ductam_logs.parsers.base import ParseOptions


def test_load_has_a_real_signature() -> None:
    sig = inspect.signature(ductam_logs.load)
    kinds = {name: p.kind for name, p in sig.parameters.items()}
    assert kinds == {"path": inspect.Parameter.POSITIONAL_OR_KEYWORD,
                     "format": inspect.Parameter.KEYWORD_ONLY,
                     "options": inspect.Parameter.KEYWORD_ONLY,
                     "allow_roots": inspect.Parameter.KEYWORD_ONLY}
    names = {"Trial": Trial, "ParseOptions": ParseOptions}
    hints = typing.get_type_hints(ductam_logs.load, localns=names)
    assert hints["return"] is Trial
    assert hints["options"] == ParseOptions | None
    with pytest.raises(TypeError):
        ductam_logs.load("x.ulg", "ulog")  # type: ignore[misc]   # keyword-only


def test_load_passes_format_and_options_through(shared_data: Path) -> None:
    ulog = shared_data / "ulog" / "pyulog_sample.ulg"
    sniffed = ductam_logs.load(ulog)
    named = ductam_logs.load(str(ulog), format="ulog",
                             options=ParseOptions(source_id="fcu",
                                                  vehicle=VehicleParams(mass_kg=1.5)))
    assert [s.id for s in named.sources] == ["fcu"]
    assert named.meta.vehicle.mass_kg == 1.5 and sniffed.meta.vehicle.mass_kg == 0.987
    assert [s.kind for s in named.streams] == [s.kind for s in sniffed.streams]
    with pytest.raises(ParseError, match="ulog"):
        ductam_logs.load(ulog, format="vicon-csv")
