"""Overlays of a campaign's repeated trials: traces (built, bounded, written and read back),
one line per trial in the SVG, embedded TrueType fonts in the PDF, box-plot statistics, the
skip of unchanged figures. The end-to-end campaign is in test_campaign_groups.py."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
import zlib
from dataclasses import replace
from pathlib import Path

import matplotlib
import numpy as np
import pytest
import report_trials as rt

from ductam_logs.errors import ReportError
from ductam_logs.metrics.catalog import metric
from ductam_logs.model.trial import Mode
from ductam_logs.reports.campaign_figures import box_stats, write_metric_figures
from ductam_logs.reports.campaign_overlays import write_overlays
from ductam_logs.reports.campaign_stats import group_table
from ductam_logs.reports.campaign_traces import (
    TRACE_POINTS,
    Channel,
    Series,
    TrialTrace,
    load_trace,
    trace_of,
    write_trace,
)
from ductam_logs.reports.metrics_bridge import assemble

SVG = "{http://www.w3.org/2000/svg}"


def trial_lines(svg: Path) -> dict[str, int]:
    """``<g id="trials-...">`` of an SVG -> number of ``<path>`` elements in it."""
    root = ET.parse(svg).getroot()
    return {g.get("id", ""): len(g.findall(f".//{SVG}path"))
            for g in root.iter(f"{SVG}g") if g.get("id", "").startswith("trials-")}


def pdf_fonts(pdf: Path) -> tuple[list[bytes], bytes]:
    """(every ``/Subtype /...`` of the PDF's objects, the raw and inflated bytes together)."""
    raw = pdf.read_bytes()
    inflated = []
    for m in re.finditer(rb"stream\r?\n", raw):
        end = raw.find(b"endstream", m.end())
        try:
            inflated.append(zlib.decompress(raw[m.end():end]))
        except zlib.error:
            continue          # an uncompressed stream: already in raw
    text = raw + b"\n".join(inflated)
    return re.findall(rb"/Subtype\s*/(\w+)", text), text


def assert_embedded_truetype(pdf: Path) -> None:
    subtypes, text = pdf_fonts(pdf)
    assert b"Type3" not in subtypes, pdf
    assert b"/Type3" not in text
    assert b"CIDFontType2" in subtypes or b"TrueType" in subtypes, subtypes
    assert b"/FontFile2" in text          # the TrueType program is embedded, not referenced


@pytest.fixture(scope="module")
def carts() -> list[TrialTrace]:
    """Traces of three cart pushes, two duct and one quad, contact at 3.0, 3.4 and 3.8 s."""
    out = []
    for i, (mode, c0) in enumerate(((Mode.DUCT, 3.0), (Mode.DUCT, 3.4), (Mode.QUAD, 3.8))):
        trial = rt.cart(mode, name=f"cart-{i}", contact=(c0, 9.2))
        out.append(trace_of(assemble(trial), f"cart-{i}"))
    return out


def test_cart_traces_are_aligned_at_the_first_contact(carts: list[TrialTrace]) -> None:
    for trace, c0 in zip(carts, (3.0, 3.4, 3.8), strict=True):
        assert trace.aligned_at == "first-contact"
        assert trace.offset_s == pytest.approx(c0, abs=0.15)
        assert trace.contacts and trace.contacts[0][0] == pytest.approx(0.0)
        obj = trace.get(Channel.OBJECT)
        assert obj is not None
        # the cart is carried 2 m: its displacement ends at 2 m, and starts at contact (t = 0)
        assert obj.values[-1] == pytest.approx(2.0, abs=1e-6)
        moving = obj.t_s[obj.values > 0.01]
        assert moving[0] == pytest.approx(0.0, abs=0.15)
        duct = trace.get(Channel.DUCT)
        assert duct is not None and duct.values.max() == pytest.approx(20000.0)
        assert trace.get(Channel.REF_X) is None          # no setpoint in these trials


def test_figure8_trace_error_is_the_offset_flown() -> None:
    trial = rt.figure8(Mode.QUAD, offset_m=0.07)
    trace = trace_of(assemble(trial), "f8")
    err = trace.get(Channel.XY_ERROR)
    assert err is not None
    np.testing.assert_allclose(err.values, 7.0, atol=1e-6)      # cm, a constant x error
    assert trace.aligned_at == "lap-start"
    x = trace.get(Channel.X)
    pos = trial.frame("position")
    assert x is not None and pos is not None
    # every kept sample is one of the trial's own samples, on the shifted clock
    idx = np.searchsorted(pos["t"].to_numpy(), x.t_s + trace.offset_s)
    np.testing.assert_allclose(pos["x"].to_numpy()[idx], x.values)


def test_a_long_flight_gives_a_bounded_trace(tmp_path: Path) -> None:
    trial = rt.figure8(Mode.DUCT, rate_hz=250.0, laps=60)        # 10 minutes at 250 Hz
    trace = trace_of(assemble(trial), "long")
    assert {s.channel for s in trace.series} >= {Channel.X, Channel.Y, Channel.PITCH,
                                                 Channel.XY_ERROR, Channel.DUCT}
    for s in trace.series:
        assert s.t_s.size <= TRACE_POINTS * 4 // 3 + 2, s.channel
    path = write_trace(tmp_path, trace)
    assert path.stat().st_size < 200_000


def test_trace_round_trip_and_bad_files(tmp_path: Path, carts: list[TrialTrace]) -> None:
    path = write_trace(tmp_path, carts[0])
    back = load_trace(path)
    assert (back.key, back.task, back.mode, back.aligned_at) == ("cart-0", "cart", "duct",
                                                                  "first-contact")
    assert [s.channel for s in back.series] == [s.channel for s in carts[0].series]
    for a, b in zip(back.series, carts[0].series, strict=True):
        np.testing.assert_allclose(a.values, b.values, rtol=1e-6, atol=1e-3)  # float32
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ReportError, match=r"bad\.npz"):
        load_trace(bad)
    with pytest.raises(ReportError, match=r"missing\.npz"):
        load_trace(tmp_path / "missing.npz")


def test_overlays_draw_one_line_per_trial(tmp_path: Path, carts: list[TrialTrace]) -> None:
    before = matplotlib.rcParams["pdf.fonttype"]
    # a drawer pushed in duct mode only: its group's own figure (no duct-vs-quad for it)
    drawer = replace(carts[0], key="drawer-0", name="drawer-0", task="drawer")
    figs = write_overlays(tmp_path, [*carts, drawer])
    assert matplotlib.rcParams["pdf.fonttype"] == before       # the style is scoped
    stems = {f.stem for f in figs}
    # the cart groups are shown whole side by side: no figure of each cart group alone
    assert stems == {"overlay-cart-duct-vs-quad", "overlay-drawer-duct"}
    folder = tmp_path / "figures"
    both = trial_lines(folder / "overlay-cart-duct-vs-quad.svg")
    # pitch, object displacement and duct speed; no force stream in these trials
    assert both == {"trials-duct-pitch": 2, "trials-duct-object": 2, "trials-duct-duct": 2,
                    "trials-quad-pitch": 1, "trials-quad-object": 1, "trials-quad-duct": 1}
    assert trial_lines(folder / "overlay-drawer-duct.svg") == {
        "trials-duct-pitch": 1, "trials-duct-object": 1, "trials-duct-duct": 1}
    # one cart trial fewer: one line fewer in its column
    fewer = trial_lines(write_overlays(tmp_path / "fewer", carts[1:])[0].files[1])
    assert fewer == {**both, "trials-duct-pitch": 1, "trials-duct-object": 1,
                     "trials-duct-duct": 1}
    for stem in stems:
        assert_embedded_truetype(folder / f"{stem}.pdf")
    text = (folder / "overlay-cart-duct-vs-quad.svg").read_text(encoding="utf-8")
    assert "<text" in text and "first contact" in text     # SVG text is text
    assert "cart / duct (n = 2)" in text and "cart / quad (n = 1)" in text


def test_overlay_ticks_are_fixed_and_labelled_exactly() -> None:
    from matplotlib.figure import Figure

    from ductam_logs.reports.campaign_figures import fixed_ticks

    cases = {(4.3, 12.9): ["5.0", "7.5", "10.0", "12.5"],
             (-0.93, 0.95): ["-0.5", "0.0", "0.5"],
             (-4.5, 28.5): ["0", "10", "20"],
             (1100.0, 21000.0): ["5000", "10000", "15000", "20000"],
             (0.0012, 0.0049): ["0.002", "0.003", "0.004"]}
    for limits, labels in cases.items():
        ax = Figure().add_subplot()
        ax.set_ylim(*limits)
        fixed_ticks(ax.yaxis, limits)
        assert [t.get_text() for t in ax.get_yticklabels()] == labels, limits
        assert ax.get_ylim() == limits                 # every tick inside: no rescale
        np.testing.assert_allclose([float(x) for x in labels], ax.get_yticks())


def test_unchanged_figures_are_not_redrawn(tmp_path: Path, carts: list[TrialTrace]) -> None:
    drawer = replace(carts[0], key="drawer-0", name="drawer-0", task="drawer")
    write_overlays(tmp_path, [*carts, drawer])
    both = tmp_path / "figures" / "overlay-cart-duct-vs-quad.svg"
    alone = tmp_path / "figures" / "overlay-drawer-duct.svg"
    first, first_alone = both.stat().st_ino, alone.stat().st_ino
    write_overlays(tmp_path, [*carts, drawer])
    assert both.stat().st_ino == first and alone.stat().st_ino == first_alone
    changed = [carts[0], carts[1],
               TrialTrace("cart-2", "cart-2", "cart", "quad", "first-contact", 3.8, "rpm",
                          (Series(Channel.PITCH, np.arange(5.0), np.ones(5)),)), drawer]
    write_overlays(tmp_path, changed)
    assert alone.stat().st_ino == first_alone    # the drawer's trial did not change
    assert both.stat().st_ino != first           # a cart trial did: redrawn
    got = trial_lines(both)
    assert got["trials-quad-pitch"] == 1 and "trials-quad-object" not in got


def test_box_stats_equal_matplotlib_boxplot_stats() -> None:
    from matplotlib.cbook import boxplot_stats

    rng = np.random.default_rng(5)
    for x in (rng.normal(0, 1, 31), np.r_[rng.normal(0, 1, 20), 9.0, -7.0], np.array([2.0])):
        ref = boxplot_stats(x)[0]
        assert box_stats(x) == pytest.approx((ref["whislo"], ref["q1"], ref["med"], ref["q3"],
                                              ref["whishi"]))


def test_metric_figures_have_truetype_fonts_and_text_metrics_are_refused(
        tmp_path: Path) -> None:
    import pandas as pd

    table = pd.DataFrame({"key": ["a", "b", "c"], "status": ["ok"] * 3,
                          "task": ["cart"] * 3, "mode": ["duct", "quad", "quad"],
                          "m.tracking_rmse_xy_m": [0.1, 0.2, 0.3],
                          "m.mean_abs_pitch_deg": [1.0, 2.0, 4.0]})
    g = group_table(table, ("task", "mode"))
    # two figures in two worker processes: the jobs must pickle
    files = write_metric_figures(tmp_path, g, (metric("tracking_rmse_xy_m"),
                                               metric("mean_abs_pitch_deg")), workers=2)
    assert [f.name for f in files] == ["tracking_rmse_xy_m.pdf", "tracking_rmse_xy_m.svg",
                                       "mean_abs_pitch_deg.pdf", "mean_abs_pitch_deg.svg"]
    assert_embedded_truetype(files[0])
    svg = ET.parse(files[1]).getroot()
    points = {g.get("id"): len(g.findall(f".//{SVG}use")) for g in svg.iter(f"{SVG}g")
              if g.get("id", "").startswith("trials-")}
    assert points == {"trials-duct": 1, "trials-other": 2}     # one marker per trial
    # the one rule: a text metric of the index has no statistics, asked for it is an error
    with pytest.raises(ValueError, match="task_outcome"):
        write_metric_figures(tmp_path, g, (metric("task_outcome"),))


def test_figures_drawn_in_worker_processes_are_the_same_files(
        tmp_path: Path, carts: list[TrialTrace]) -> None:
    """The forked drawing gives the serial bytes. It forks only in a single-threaded process,
    and a test process may have threads (pytest-xdist's channel), so the parallel drawing runs
    in a fresh interpreter that asserts it is single-threaded and that it forked."""
    import pickle
    import subprocess
    import sys

    # two figures (a side-by-side and a single group's), so there is something to share out
    carts = [*carts, replace(carts[0], key="drawer-0", name="drawer-0", task="drawer")]
    serial = write_overlays(tmp_path / "one", carts, workers=1)
    assert len(serial) == 2
    (tmp_path / "carts.pkl").write_bytes(pickle.dumps(carts))
    script = f"""
import concurrent.futures as cf, pickle, threading
from concurrent.futures.process import ProcessPoolExecutor
from pathlib import Path
from ductam_logs.reports.campaign_overlays import write_overlays
pools = []
class Counted(ProcessPoolExecutor):
    def __init__(self, *args, **kwargs):
        pools.append(args)
        super().__init__(*args, **kwargs)
cf.ProcessPoolExecutor = Counted
carts = pickle.loads(Path({str(tmp_path / "carts.pkl")!r}).read_bytes())
assert threading.active_count() == 1
write_overlays(Path({str(tmp_path / "two")!r}), carts, workers=2)
assert pools, "the figures were not drawn in forked workers"
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    parallel = sorted(p for p in (tmp_path / "two").rglob("*")
                      if p.is_file() and not p.name.startswith("."))  # not the digests
    assert [p.name for p in parallel] == sorted(f.name for o in serial for f in o.files)
    for o in serial:
        for fa in o.files:
            assert fa.read_bytes() == (tmp_path / "two" / fa.relative_to(tmp_path / "one")
                                       ).read_bytes(), fa.name
