"""Every page type in a real browser: interactive panels render offline and read well.

Per page (figure-8, interaction, rig from code; a real PX4 ULog, a ROS 1 bag and two mocap CSVs
from ../shared/data): headless Chromium driven over the DevTools pipe (:mod:`report_cdp`) opens
the written report and checks

* no console error or warning, no uncaught exception, no CSP violation, the page's own error box
  empty;
* no request leaves the page (every URL it asked for is ``file:`` or ``data:``);
* one Bokeh plot per panel section, each with at least one glyph and a data area whose pixels
  are not blank (cut out of the page's screenshot);
* no legend box overlaps its plot's data area (boxes from BokehJS's own layout);
* the time panels share one x range (one linked time axis), legends hide series on click.

A full-page screenshot of each is written next to the report (and copied to
``$DUCTAM_SCREENSHOT_DIR`` when set).
"""

from __future__ import annotations

import io
import os
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import report_trials as rt
from report_cdp import CHROMIUM, Browser, Chromium, PageLog

import ductam_logs
from ductam_logs.model.trial import Mode, Trial
from ductam_logs.reports.html import write_trial_html
from ductam_logs.reports.metrics_bridge import assemble

pytestmark = pytest.mark.browser

FIGURES = "Bokeh.index.roots.filter(v => v.model.type === 'Figure')"
READY = (f"window.Bokeh !== undefined && {FIGURES}.length === "
         "document.querySelectorAll('section.panel').length && "
         f"{FIGURES}.every(v => v.has_finished())")

#: Per Bokeh root: host box (page px), data-area box and legend boxes (canvas px), glyph count.
MEASURE = r"""
(() => {
  const out = [];
  for (const v of Bokeh.index.roots.filter(v => v.model.type === "Figure")) {
    const host = v.el.getBoundingClientRect();
    let frame = null, legends = [], glyphs = 0, visible = 0;
    for (const rv of v.computed_renderer_views) {
      const b = rv.bbox;
      if (rv.model.type === "Legend" && rv.model.visible) {
        legends.push([b.x0, b.y0, b.x1, b.y1]);
      }
      if (rv.model.type === "GlyphRenderer") {
        glyphs += 1; if (rv.model.visible) { visible += 1; }
      }
    }
    const axes = v.computed_renderer_views.filter(rv => rv.model.type === "LinearAxis"
                                                   || rv.model.type === "LogAxis");
    const bottom = axes.find(a => a.bbox.x1 - a.bbox.x0 > a.bbox.y1 - a.bbox.y0);
    const left = axes.find(a => a !== bottom);
    if (bottom && left) { frame = [left.bbox.x1, 30, bottom.bbox.x1, bottom.bbox.y0]; }
    const fb = v.frame_view && v.frame_view.bbox;
    if (fb && fb.width > 0) { frame = [fb.x0, fb.y0, fb.x1, fb.y1]; }
    out.push({host: [host.x + scrollX, host.y + scrollY, host.width, host.height],
              frame, legends, glyphs, visible, xrange: v.model.x_range.id,
              kind: v.el.closest("section.panel").dataset.kind});
  }
  return out;
})()
"""


#: Seconds a page is watched after it is ready before its log and error box are read: late
#: console errors, exceptions and requests land in them meanwhile.
WATCH_S = 1.5


def _chromium() -> None:
    if not CHROMIUM.is_file():
        pytest.skip(f"{CHROMIUM} not found: the browser tests need Debian's chromium "
                    "(run 'apt-get install chromium' as root, then re-run pytest)")


@pytest.fixture(scope="module")
def chromium() -> Iterator[Chromium]:
    """One Chromium for the module's pages (opened in turn in its one tab: tests/report_cdp.py)."""
    _chromium()
    with Chromium() as browser:
        yield browser


def _overlap(a: list[float], b: list[float]) -> float:
    """Area of the intersection of two (x0, y0, x1, y1) boxes."""
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return max(w, 0.0) * max(h, 0.0)


def _png_rgb(png: bytes) -> np.ndarray:
    import matplotlib.image as mpimg

    return np.asarray(mpimg.imread(io.BytesIO(png), format="png"))[..., :3]


def _check_page(chromium: Chromium, page: Path, width: int = 1400,
                then: Callable[[Browser], None] | None = None) -> list[dict[str, Any]]:
    """Open ``page``, run every check of the module docstring, return the measured plots.

    The plots are measured and the screenshot taken as soon as the page is ready; its log and
    error box are read once it has been watched for ``WATCH_S`` seconds since (the time of the
    measures and the pixel checks counts: no fixed sleep after them).

    ``then(browser)``: a test's own checks on the same loaded page afterwards (a page load costs
    Chromium 5-6 s CPU); the module's console / exception / request checks stay on what the
    page logged before them, as when each test loaded the page again.
    """
    _chromium()
    html = page.read_text(encoding="utf-8")
    sections = html.count('<section class="panel"')
    with Browser(width, 1000, chromium) as browser:
        browser.open(page, READY, settle=0.0)
        plots: list[dict[str, Any]] = browser.eval(MEASURE)
        assert len(plots) == sections > 0
        # one full-page screenshot, each plot's data area cut out of it (a clipped capture per
        # plot re-renders the page each time); a plot below the captured height gets its own
        full = browser.screenshot(page.with_suffix(".png"))
        image = _png_rgb(full)
        assert float(image.std()) > 0.05
        for i, plot in enumerate(plots):
            assert plot["glyphs"] >= 1, plot
            frame = plot["frame"]
            assert frame is not None and frame[2] - frame[0] > 200, plot
            for legend in plot["legends"]:
                assert _overlap(legend, frame) == 0.0, (i, legend, frame)
            x, y = plot["host"][0], plot["host"][1]
            clip = {"x": x + frame[0] + 1, "y": y + frame[1] + 1,
                    "width": frame[2] - frame[0] - 2, "height": frame[3] - frame[1] - 2}
            x0, y0 = round(clip["x"]), round(clip["y"])
            x1, y1 = x0 + round(clip["width"]), y0 + round(clip["height"])
            if y1 <= image.shape[0] and x1 <= image.shape[1]:
                area = image[y0:y1, x0:x1]
            else:
                area = _png_rgb(browser.screenshot(page.with_suffix(f".plot{i}.png"), clip))
            assert area.size > 0 and float(area.std()) > 0.01, \
                f"plot {i} of {page.name} looks blank"
        # the page watched for WATCH_S after it was ready (the checks above ran meanwhile)
        browser.watch_until(WATCH_S)
        errors = browser.eval("document.getElementById('js-errors').textContent")
        log = PageLog(*(list(entries) for entries in (browser.log.console,
                                                       browser.log.exceptions,
                                                       browser.log.log, browser.log.requests)))
        if then is not None:
            then(browser)
    assert errors == ""
    assert [c for c in log.console if c.startswith(("error", "warning", "assert"))] == []
    assert log.exceptions == []
    assert [e for e in log.log if e.startswith(("error", "warning"))] == []
    assert [u for u in log.requests if not u.startswith(("file:", "data:"))] == []
    target = os.environ.get("DUCTAM_SCREENSHOT_DIR")
    if target:
        Path(target).mkdir(parents=True, exist_ok=True)
        shutil.copy(page.with_suffix(".png"), Path(target) / page.with_suffix(".png").name)
    time_ranges = {p["xrange"] for p in plots if p["kind"] in ("time", "spectrogram")}
    assert len(time_ranges) <= 1                      # one linked time axis
    return plots


def _write(trial: Trial, out: Path) -> Path:
    return write_trial_html(assemble(trial), out)


def test_figure8_page(chromium: Chromium, tmp_path: Path) -> None:
    plots = _check_page(chromium, _write(rt.figure8(Mode.DUCT), tmp_path))
    assert sum(p["kind"] == "time" for p in plots) >= 6


@pytest.fixture(scope="module")
def cart_page(chromium: Chromium, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The interaction page, loaded once for the tests that read it: the module's checks, then
    the time link and the legend click (screen media), then print media."""
    page = _write(rt.cart(), tmp_path_factory.mktemp("cart-page"))
    seen: dict[str, Any] = {}

    def interact_then_print(browser: Browser) -> None:
        _links_time_and_hides_on_click(browser, seen)
        _print_media(browser, page, seen)

    _check_page(chromium, page, then=interact_then_print)
    return seen


def test_interaction_page_links_time_and_hides_series_on_legend_click(
        cart_page: dict[str, Any]) -> None:
    linked, where, hidden = cart_page["linked"], cart_page["where"], cart_page["hidden"]
    assert len(linked) >= 3 and all(pair == [4.0, 5.0] for pair in linked)
    assert where[2] is True                 # the first legend entry's series shown before
    assert hidden is False                  # and hidden by the click


def _links_time_and_hides_on_click(browser: Browser, seen: dict[str, Any]) -> None:
    """On the loaded interaction page: one time range moves every time plot; a click on a
    legend entry hides its series (what it measured goes into ``seen``)."""
    seen["linked"] = browser.eval(r"""(() => {
      const views = Bokeh.index.roots.filter(v => v.model.type === "Figure").filter(
          v => v.el.closest("section.panel").dataset.kind === "time");
      const r = views[0].model.x_range; r.start = 4.0; r.end = 5.0;
      return views.map(v => [v.model.x_range.start, v.model.x_range.end]);
    })()""")
    # click the first legend entry of the first time plot: its series is hidden
    where = seen["where"] = browser.eval(r"""(() => {
      const v = Bokeh.index.roots.filter(v => v.model.type === "Figure").find(
          v => v.el.closest("section.panel").dataset.kind === "time");
      v.el.scrollIntoView();
      const legend = v.computed_renderer_views.find(rv => rv.model.type === "Legend");
      const host = v.el.getBoundingClientRect();
      const item = legend.model.items[0];
      return [host.x + legend.bbox.x0 + 30, host.y + legend.bbox.y0 + 14,
              item.renderers[0].visible];
    })()""")
    browser.frames()                       # scrolled into view and drawn
    for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
        browser.call("Input.dispatchMouseEvent", {"type": kind, "x": where[0],
                                                  "y": where[1], "button": "left",
                                                  "clickCount": 1})
    browser.frames()                       # the click handled and redrawn
    seen["hidden"] = browser.eval(r"""(() => {
      const v = Bokeh.index.roots.filter(v => v.model.type === "Figure").find(
          v => v.el.closest("section.panel").dataset.kind === "time");
      const legend = v.computed_renderer_views.find(rv => rv.model.type === "Legend");
      return legend.model.items[0].renderers[0].visible;
    })()""")


def _print_media(browser: Browser, page: Path, seen: dict[str, Any]) -> None:
    """Print media on the loaded page: how many static images there are, how many are shown
    (taller than 50 px and decoded), how many canvas plots are still shown."""
    browser.call("Emulation.setEmulatedMedia", {"media": "print"})
    browser.frames()                       # laid out for print
    seen["print"] = browser.eval(r"""(() => {
      const imgs = [...document.querySelectorAll('img.print-only')];
      const plots = [...document.querySelectorAll('.screen-only')];
      return [imgs.length, imgs.filter(i => i.getBoundingClientRect().height > 50
                                          && i.naturalWidth > 0).length,
              plots.filter(p => p.getBoundingClientRect().height > 0).length];
    })()""")
    browser.screenshot(page.with_suffix(".print.png"))


def test_rig_page(chromium: Chromium, tmp_path: Path) -> None:
    page = _write(rt.rig(), tmp_path)
    _check_page(chromium, page)
    html = page.read_text(encoding="utf-8")
    assert 'id="panel-fig5-force"' in html and 'id="panel-fig5-required-pitch"' in html


def test_real_px4_ulog_page(chromium: Chromium, shared_data: Path, tmp_path: Path) -> None:
    trial = ductam_logs.load(shared_data / "aerial" / "ats_tactip1_px4.ulg")
    page = _write(trial, tmp_path)
    plots = _check_page(chromium, page)
    html = page.read_text(encoding="utf-8")
    for key in ("pos-x", "vel-vx", "att-roll", "rate-wx", "act-0", "accel-psd",
                "accel-spectrogram", "gyro-psd",
                # the log's estimator_innovations / _test_ratios (external vision fused:
                # EKF2_EV_CTRL = 11) and vehicle_imu_status of its three IMUs
                "innov-pos", "innov-yaw", "innov-ratio", "vibe-accel", "vibe-gyro",
                "vibe-coning"):
        assert f'id="panel-{key}"' in html
    assert 'id="panel-innov-vel"' not in html        # ev_hvel / ev_vvel are 0: not fused
    assert "every velocity innovation is 0 (not fused in this log)" in html
    assert "not read by the ULog parser" not in html
    assert "not stated by the log or a manifest; the metrics that need a vehicle assume the " \
           "paper&#x27;s DuctAM" in html
    assert len(plots) >= 15
    assert page.stat().st_size < 3_000_000


def test_old_px4_ulog_page_marks_parameter_changes(chromium: Chromium,
        shared_data: Path, tmp_path: Path) -> None:
    """pyulog's sample (2016-era PX4): COM_AUTOS_PAR changed 4 times in flight, rate setpoint
    logged, ekf2_innovations never stamped and estimator_status.vibe logged as 0 (the EKF did
    not run)."""
    trial = ductam_logs.load(shared_data / "ulog" / "pyulog_sample.ulg")
    page = _write(trial, tmp_path)
    _check_page(chromium, page)
    html = page.read_text(encoding="utf-8")
    for key in ("rate-wx", "rate-wy", "rate-wz", "params", "pos-z"):
        assert f'id="panel-{key}"' in html
    assert "setpoint (vehicle_rates_setpoint)" in html
    assert "COM_AUTOS_PAR" in html and "parameter change" in html
    assert "ekf2_innovations: all 3271 messages are stamped 0 us" in html
    assert "0 throughout in estimator_status" in html
    assert not [k for k in ("innov-pos", "vibe-dvel") if f'id="panel-{k}"' in html]


def test_ros_bag_page(chromium: Chromium, shared_data: Path, tmp_path: Path) -> None:
    trial = ductam_logs.load(shared_data / "bags" / "robot_localization_test1.bag")
    page = _write(trial, tmp_path)
    _check_page(chromium, page)
    html = page.read_text(encoding="utf-8")
    assert 'id="panel-accel-psd"' in html and 'id="panel-rate-wz"' in html
    assert 'id="panel-act-0"' not in html and "Estimator innovations" not in html


@pytest.mark.parametrize("name", ["motive_v1.21_rigid_body.csv", "vicon_nexus_trajectories.csv"])
def test_mocap_csv_page(chromium: Chromium, shared_data: Path, tmp_path: Path, name: str) -> None:
    trial = ductam_logs.load(shared_data / "mocap" / name)
    page = _write(trial, tmp_path)
    _check_page(chromium, page)
    assert 'id="panel-markers-0"' in page.read_text(encoding="utf-8")


def test_campaign_index_fits_900_px(chromium: Chromium, tmp_path: Path) -> None:
    """The index table (14 columns) does not overflow a 900 px window; the verdict is seen."""
    from ductam_logs.campaign import CampaignOptions, run_campaign

    _chromium()
    root = tmp_path / "trials"
    rt.write_trial_dir(rt.figure8(Mode.DUCT, name="figure8-duct-long-trial-name-s0"),
                       root / "f8-duct")
    rt.write_trial_dir(rt.cart(), root / "cart")
    out = tmp_path / "out"
    run_campaign(root, CampaignOptions(out, ("html",), jobs=1))
    with Browser(900, 900, chromium) as browser:
        browser.open(out / "index.html", "document.documentElement.dataset.sortable === '1'")
        sizes = browser.eval(r"""(() => {
          const heads = [...document.querySelectorAll('#trials thead th')];
          const verdict = heads.find(h => h.textContent.trim() === 'verdict');
          return [document.documentElement.scrollWidth, window.innerWidth,
                  verdict.getBoundingClientRect().right,
                  document.querySelector('#trials').getBoundingClientRect().right];
        })()""")
        browser.screenshot(out / "index-900.png")
        log = browser.log
    scroll_width, inner, verdict_right, table_right = sizes
    assert scroll_width <= inner == 900
    assert verdict_right <= inner and table_right <= inner
    assert log.exceptions == [] and [u for u in log.requests
                                     if not u.startswith(("file:", "data:"))] == []


def test_print_media_shows_the_static_svgs_instead_of_the_canvas(
        cart_page: dict[str, Any]) -> None:
    total, visible, canvases = cart_page["print"]
    assert total == visible > 0 and canvases == 0


def test_comparison_page_overlays_on_one_clock(chromium: Chromium, tmp_path: Path) -> None:
    from ductam_logs.reports.comparison import render_comparison_html

    duct = assemble(rt.cart(name="cart-duct", contact=(3.0, 9.2)))
    quad = assemble(rt.cart(Mode.QUAD, name="cart-quad", contact=(4.0, 10.0)))
    page = tmp_path / "compare-cart.html"
    page.write_text(render_comparison_html([duct, quad], align_at="first-contact"),
                    encoding="utf-8")
    starts: list[Any] = []

    def contact_starts(browser: Browser) -> None:  # both trials' first contacts start at t = 0
        starts.extend(browser.eval(r"""(() => {
          const v = Bokeh.index.roots.filter(v => v.model.type === "Figure").find(
              v => v.el.closest("section.panel").dataset.kind === "time");
          return v.model.renderers.filter(r => r.name && r.name.startsWith("contact"))
              .map(r => r.data_source.data.x0[0]);
        })()"""))

    plots = _check_page(chromium, page, then=contact_starts)
    assert sum(p["kind"] == "time" for p in plots) >= 4 and plots[0]["kind"] == "xy"
    assert starts == [0.0, 0.0]
