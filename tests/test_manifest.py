"""trial.toml: validation errors name the key and value; the loader follows the manifest."""

from __future__ import annotations

from pathlib import Path

import pytest

from ductam_logs.errors import ParseError
from ductam_logs.model import FrameConvention, Mode, Task
from ductam_logs.parsers.manifest import read_manifest


def _write(tmp_path: Path, text: str) -> Path:
    (tmp_path / "flight.ulg").write_bytes(b"ULog\x01\x12\x35\x01" + bytes(8))
    p = tmp_path / "trial.toml"
    p.write_text(text)
    return p


def test_full_manifest(tmp_path: Path) -> None:
    m = read_manifest(_write(tmp_path, """
name = "cart-duct-s0"
task = "cart"
mode = "duct"
objects = ["cart"]
[vehicle]
mass_kg = 1.1
duct_channels = [7, 8]
[[sources]]
path = "flight.ulg"
role = "flight_log"
frame = "ned_to_enu"
clock_offset_s = -3
[sources.bodies]
DuctAM = "vehicle"
"""))
    assert (m.name, m.task, m.mode, m.objects) == ("cart-duct-s0", Task.CART, Mode.DUCT, ("cart",))
    assert m.vehicle.mass_kg == 1.1 and m.vehicle.duct_channels == (7, 8)
    (s,) = m.sources
    assert s.path == tmp_path / "flight.ulg"
    assert s.frame is FrameConvention.NED_TO_ENU and s.clock_offset_s == -3.0
    assert dict(s.bodies) == {"DuctAM": "vehicle"}


@pytest.mark.parametrize(("body", "needle"), [
    ('task = "juggling"\n[[sources]]\npath = "flight.ulg"', "task = 'juggling' is not one of"),
    ('[[sources]]\npath = "flight.ulg"\nframe = "xyz"', "frame = 'xyz' is not one of"),
    ('[[sources]]\npath = "missing.ulg"', "does not exist"),
    ('name = "x"', "no [[sources]]"),
    ('colour = 1\n[[sources]]\npath = "flight.ulg"', "unknown keys ['colour']"),
    ('[vehicle]\nmass_kg = -1\n[[sources]]\npath = "flight.ulg"', "must be positive"),
    ('[vehicle]\nwings = 2\n[[sources]]\npath = "flight.ulg"', "not a vehicle setting"),
    ('[[sources]]\npath = "flight.ulg"\nclock_offset_s = "soon"', "should be a int or float"),
    ("this is = not toml [", "not valid TOML"),
])
def test_bad_manifests_name_key_and_value(tmp_path: Path, body: str, needle: str) -> None:
    path = _write(tmp_path, body)
    with pytest.raises(ParseError) as err:
        read_manifest(path)
    assert needle in str(err.value)
    assert str(err.value).startswith(str(path))
    assert "\n" not in str(err.value)


def test_setup_table_becomes_trial_extra(tmp_path: Path) -> None:
    m = read_manifest(_write(tmp_path, """
[setup]
payload_kg = 3.87
variant = "stand"
[[sources]]
path = "flight.ulg"
"""))
    assert dict(m.setup) == {"payload_kg": "3.87", "variant": "stand"}
    bad = '[setup]\npayload_kg = [1]\n[[sources]]\npath = "flight.ulg"'
    with pytest.raises(ParseError, match=r"setup\.payload_kg"):
        read_manifest(_write(tmp_path, bad))
