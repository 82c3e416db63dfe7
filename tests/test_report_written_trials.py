"""Reports of simulated interaction trials read back from their files, as the demo and a lab
meet them (not the in-memory trials of the other report tests).

Streams decoded in bulk from an MCAP hold read-only numpy buffers; a panel that changed a column
in place (the door's yaw unwrapped into the frame's own array) failed only on trials read from
files: ``ValueError: assignment destination is read-only`` for both door trials of the demo.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from sim_cache import simulate_cached

from ductam_logs.parsers.loader import load
from ductam_logs.reports.pipeline import report_trial
from ductam_logs.sim import writers


@pytest.mark.parametrize(("scenario", "title"), [
    ("door", "Door angle: door"), ("crate", "Crate tilt: crate"), ("cart", "Cart travel: cart"),
    ("drawer", "Drawer travel: drawer")])
def test_interaction_trial_from_files_reports(tmp_path: Path, scenario: str, title: str):
    trial_dir = Path(writers.write_trial(simulate_cached(scenario, "duct", seed=0),
                                         tmp_path / scenario))
    trial = load(trial_dir)
    before = {id(s): s.data.copy() for s in trial.streams}
    done = report_trial(trial, tmp_path / "out", scenario, ["html"])
    html = (tmp_path / "out" / f"{scenario}.html").read_text(encoding="utf-8")
    assert done.outputs and title in html  # the object's own motion panel
    for s in trial.streams:  # the report changes no stream of the trial
        pre = before[id(s)]
        assert list(pre.columns) == list(s.data.columns)
        for c in pre.columns:
            a, b = pre[c].to_numpy(), s.data[c].to_numpy()
            if a.dtype.kind == "f":
                np.testing.assert_array_equal(a, b)
            else:
                assert list(a) == list(b)


def _captions(html: str) -> dict[str, str]:
    import re
    return {m.group(1): m.group(2) for m in re.finditer(
        r'<h4>(.*?)</h4>.*?<p class="caption">(.*?)</p>', html, flags=re.S)}


def test_a_source_left_on_its_own_clock_is_said_on_every_panel_that_draws_it(tmp_path: Path):
    """A 4 s cart trial is too short for the clock alignment (it needs 5 s of overlap): the
    Vicon and onboard clocks stay their own, and each panel drawing them says so; the
    full-length trial, aligned, says it nowhere."""
    short = load(Path(writers.write_trial(simulate_cached("cart", "duct", seed=0, duration_s=4.0),
                                          tmp_path / "short")))
    done = report_trial(short, tmp_path / "out", "short", ["html"])
    assert done.report.alignment is not None
    left = {s.source for s in done.report.alignment.sources if not s.applied}
    assert left == {"mocap", "onboard"}
    caps = _captions((tmp_path / "out" / "short.html").read_text(encoding="utf-8"))
    travel = caps["Cart travel: cart"]
    assert "mocap is drawn on its own clock: it could not be aligned onto the flight log" in travel
    assert "overlaps &gt;= 5.0 s" in travel  # the alignment's own reason
    assert "own clock" in caps["Position of cart: Objects"]
    assert "mocap and onboard are drawn on their own clocks" in caps["Fig. 6: position, x"]
    # panels of the flight log alone, and the x-y path (drawn without its times), say nothing
    assert "own clock" not in caps["Tracking error per axis"]
    assert "own clock" not in caps["Raw acceleration: sensor_combined"]
    assert not any("own clock" in c for k, c in caps.items() if k.startswith("Path"))
    full = load(Path(writers.write_trial(simulate_cached("cart", "duct", seed=0),
                                         tmp_path / "full")))
    report_trial(full, tmp_path / "out", "full", ["html"])
    page = (tmp_path / "out" / "full.html").read_text(encoding="utf-8")
    assert "own clock" not in page
