"""trial.toml: validation errors name the key and value; the loader follows the manifest."""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_inprocess import run_cli

from ductam_logs.errors import ParseError
from ductam_logs.model import FrameConvention, Mode, Task, VehicleParams
from ductam_logs.model.manifest import (
    MANIFEST_NAME,
    Manifest,
    SourceEntry,
    read_manifest,
    write_manifest,
)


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
    assert dict(m.setup) == {"payload_kg": 3.87, "variant": "stand"}   # typed; TrialMeta.extra: str
    bad = '[setup]\npayload_kg = [1]\n[[sources]]\npath = "flight.ulg"'
    with pytest.raises(ParseError, match=r"setup\.payload_kg"):
        read_manifest(_write(tmp_path, bad))


# --------------------------------------------------------------------------- hostile manifests
DEEP = "notes = " + "[" * 100_000 + "]" * 100_000


@pytest.mark.parametrize(("body", "needle"), [
    (DEEP, "notes: arrays or tables nested too deeply to read"),
    ("notes = " + "[" * 150 + "]" * 150, "notes = [[[...]]] should be a str"),
    ('[vehicle]\nduct_channels = ["a", "b"]', "vehicle.duct_channels = ['a', 'b']: 'a' is not a"),
    ("[vehicle]\nduct_channels = [0, -5]", "vehicle.duct_channels: [0, -5]: channel 0 is outside"),
    ("[vehicle]\nduct_channels = [5.5, 6]", "channel 5.5 is not an integer"),
    ("[vehicle]\nrotor_channels = [1, 2, 3, 5]", "must be 6 distinct channels"),
    ("[vehicle]\nmass_kg = nan", "vehicle.mass_kg: nan is not a finite number"),
    ("[vehicle]\nmass_kg = inf", "vehicle.mass_kg: inf is not a finite number"),
    ("[vehicle]\nmass_kg = 1e300", "vehicle.mass_kg: 1e+300 is above the plausible maximum"),
    ("[vehicle]\nsize_m = [0.2, -inf, 0.1]", "vehicle.size_m: -inf is not a finite number"),
    ("[vehicle]\nmass_kg = \"" + "x" * 10_000 + "\"", "vehicle.mass_kg = 'xxxxxxxxxxxx"),
    ("seed = -1", "seed = -1 is outside"),
    ("seed = true", "seed = True should be a int"),
    ("objects = [1]", "objects = [1]: 1 is not a string"),
    ("[setup]\npayload_kg = nan", "setup.payload_kg = nan is not a finite number"),
    ('["we\\nird"]\nx = 1', "unknown keys ['we\\nird']"),
])
def test_hostile_manifests_are_one_line_parse_errors(tmp_path: Path, body: str,
                                                     needle: str) -> None:
    path = _write(tmp_path, body + '\n[[sources]]\npath = "flight.ulg"\n')
    with pytest.raises(ParseError) as err:
        read_manifest(path)
    message = str(err.value)
    assert needle in message
    assert message.startswith(f"{path}: ") and "\n" not in message and len(message) < 400


@pytest.mark.parametrize("offset", ["nan", "inf", "-1e300"])
def test_clock_offset_must_be_finite_and_the_message_names_it(tmp_path: Path,
                                                              offset: str) -> None:
    path = _write(tmp_path, f'[[sources]]\npath = "flight.ulg"\nclock_offset_s = {offset}\n')
    with pytest.raises(ParseError, match=r"sources\[0\]\.clock_offset_s = .* is not a finite "
                                         r"number within \+-1e\+10$"):
        read_manifest(path)


@pytest.mark.parametrize("body", [DEEP, '[vehicle]\nduct_channels = ["a", "b"]',
                                  "[vehicle]\nmass_kg = nan", "[vehicle]\nduct_channels = [0, -5]",
                                  '[[sources]]\npath = "flight.ulg"\nclock_offset_s = nan'])
def test_cli_prints_one_error_line_and_exits_2(tmp_path: Path, body: str,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    sources = "" if "[[sources]]" in body else '\n[[sources]]\npath = "flight.ulg"\n'
    path = _write(tmp_path, body + sources)
    proc = run_cli(capsys, "inspect", str(tmp_path))   # main() in this process
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}: "), proc.stderr[-2000:]


# --------------------------------------------------------------------------- writing
def test_written_manifest_reads_back_equal(tmp_path: Path) -> None:
    for name in ("flight.ulg", "mocap.csv"):
        (tmp_path / name).write_bytes(b"x")
    m = Manifest(
        path=tmp_path / MANIFEST_NAME, name="door \"2\"", task=Task.DOOR, mode=Mode.QUAD,
        vehicle=VehicleParams(mass_kg=1.25, duct_channels=(7, 8)), objects=("door",),
        notes="line 1\nline 2", seed=42, setup={"payload_kg": 3.5, "variant": "x y", "n": 2},
        sources=(SourceEntry(tmp_path / "flight.ulg", format="ulog", role="flight_log", id="fcu",
                             frame=FrameConvention.NED_FLIP, clock_offset_s=-2.5),
                 SourceEntry(tmp_path / "mocap.csv", role="mocap", use_header_stamp=False,
                             rotation="euler_xyz", topics=("DuctAM",),
                             bodies={"Duct AM": "vehicle"})),
    )
    written = write_manifest(m, ["a comment"])
    assert written == tmp_path / MANIFEST_NAME
    assert written.read_text().startswith("# a comment\n")
    assert read_manifest(written) == m
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []


def test_the_seed_reaches_the_trial_metadata(tmp_path: Path) -> None:
    from ductam_logs.parsers.loader import find_manifest

    path = _write(tmp_path, 'seed = 11\n[[sources]]\npath = "flight.ulg"\n')
    assert find_manifest(tmp_path) == path
    assert read_manifest(path).seed == 11
    assert read_manifest(_write(tmp_path, '[[sources]]\npath = "flight.ulg"\n')).seed is None
