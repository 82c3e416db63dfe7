"""A real browser: headless Chromium opens a campaign's index and one trial report.

Checks: the page is not blank (screenshot PNG not uniform; the DOM has the table), no request
left the machine (Chromium's net log shows no page-initiated request to anything but file: /
data:, and the HTML names no other host), the console is clean (no CONSOLE lines on stderr, the
page's own error hook recorded nothing, our inline scripts ran under the CSP). Screenshots are
saved next to the reports (and copied to $DUCTAM_SCREENSHOT_DIR when set, for CI artifacts).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import report_trials as rt

from ductam_logs.campaign import CampaignOptions, run_campaign
from ductam_logs.model.trial import Mode

pytestmark = pytest.mark.browser

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--disable-extensions", "--disable-default-apps", "--no-pings",
         "--disable-domain-reliability", "--hide-scrollbars")


@dataclass(frozen=True)
class Visit:
    dom: str
    console: list[str]
    page_requests: list[str]
    screenshot: Path


def _chromium() -> Path:
    if not CHROMIUM.is_file():
        pytest.skip(f"{CHROMIUM} not found: the browser tests need Debian's chromium "
                    "(run 'apt-get install chromium' as root, then re-run pytest)")
    return CHROMIUM


def _page_requests(net_log: Path) -> list[str]:
    """URLs of requests the *page* started (Chromium's own background requests excluded).

    In the net log a page's request has an initiator (``null`` for a file: page) and a network
    isolation key of its top frame; the browser's own updater / account requests have the
    initiator ``not an origin``.
    """
    doc = json.loads(net_log.read_text(encoding="utf-8"))
    names = {v: k for k, v in doc["constants"]["logEventTypes"].items()}
    urls = []
    for event in doc["events"]:
        if names.get(event["type"]) != "URL_REQUEST_START_JOB":
            continue
        params = event.get("params", {})
        if "url" not in params or params.get("initiator") == "not an origin":
            continue                      # an end-phase record, or the browser's own request
        urls.append(str(params["url"]))
    return urls


def _visit(page: Path, tmp: Path, width: int = 1280, height: int = 2400) -> Visit:
    """One Chromium run: the DOM after load (``--dump-dom``), the screenshot of that load, the
    console on stderr and the net log."""
    exe = str(_chromium())
    profile = tmp / f"profile-{page.stem}"
    net_log = tmp / f"{page.stem}.netlog.json"
    shot = page.with_suffix(".png")
    dumped = subprocess.run(
        [exe, *FLAGS, f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0",
         f"--log-net-log={net_log}", f"--window-size={width},{height}",
         f"--screenshot={shot}", "--dump-dom", page.resolve().as_uri()],
        capture_output=True, text=True, timeout=120, check=False)
    assert dumped.returncode == 0, dumped.stderr[-2000:]
    assert shot.is_file(), dumped.stderr[-2000:]
    # every console line counts except BokehJS's one info line when the page sets its level
    console = [line for line in dumped.stderr.splitlines() if ":CONSOLE" in line
               and "setting log level to: 'warn'" not in line]
    target = os.environ.get("DUCTAM_SCREENSHOT_DIR")
    if target:
        Path(target).mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, Path(target) / shot.name)
    return Visit(dumped.stdout, console, _page_requests(net_log), shot)


def _assert_not_blank(png: Path) -> None:
    import matplotlib.image as mpimg

    img = np.asarray(mpimg.imread(png))[..., :3]
    assert img.std() > 0.05, f"{png} looks blank"
    dark = (img.mean(axis=2) < 0.3).mean()
    assert 0.001 < dark < 0.5, f"{png}: {dark:.4f} of the pixels are dark (text?)"


def _assert_clean(visit: Visit) -> None:
    assert visit.console == [], visit.console
    errors = re.search(r'<div id="js-errors">(.*?)</div>', visit.dom, re.S)
    assert errors is not None and errors.group(1).strip() == "", errors
    assert 'data-ready="1"' in visit.dom[:400]           # the error hook ran under the CSP
    offsite = [u for u in visit.page_requests if not u.startswith(("file:", "data:"))]
    assert offsite == [], offsite


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    _chromium()
    root = tmp_path_factory.mktemp("browser-lab")
    rt.write_trial_dir(rt.figure8(Mode.DUCT), root / "f8-duct")
    rt.write_trial_dir(rt.figure8(Mode.QUAD, offset_m=0.075, pitch_amp_rad=0.05),
                       root / "f8-quad")
    rt.write_trial_dir(rt.cart(subject="<script>alert(1)</script>",
                               message="<script>alert(2)</script>"), root / "cart")
    out = tmp_path_factory.mktemp("browser-out")
    run_campaign(root, CampaignOptions(out, ("html",), jobs=1))
    return out


def test_detector_sees_a_page_request(tmp_path: Path) -> None:
    """Control: a page that loads an image from loopback shows up as a page request."""
    page = tmp_path / "control.html"
    page.write_text('<html><body><p>control</p><img src="http://127.0.0.1:9/x.png">'
                    "</body></html>", encoding="utf-8")
    visit = _visit(page, tmp_path, 400, 300)
    assert "http://127.0.0.1:9/x.png" in visit.page_requests


def test_index_opens_offline_with_its_table(campaign: Path, tmp_path: Path) -> None:
    index = campaign / "index.html"
    visit = _visit(index, tmp_path)
    _assert_clean(visit)
    assert 'data-sortable="1"' in visit.dom[:400]         # the sort script ran under the CSP
    table = re.search(r'<table class="sortable" id="trials">.*?<tbody>(.*?)</tbody>', visit.dom,
                      re.S)
    assert table is not None and table.group(1).count("<tr>") == 3
    _assert_not_blank(visit.screenshot)
    html = index.read_text(encoding="utf-8")
    assert not re.search(r'(?:src|href)\s*=\s*"(?:https?:)?//', html)


def test_trial_report_opens_offline_and_draws_figures(campaign: Path, tmp_path: Path) -> None:
    page = next(p for p in campaign.glob("*.html") if p.name.startswith("cart"))
    visit = _visit(page, tmp_path, 1280, 4200)
    _assert_clean(visit)
    assert 'id="panel-att-pitch"' in visit.dom and 'id="metrics"' in visit.dom
    assert "Fig. 6: pitch-angle profile" in visit.dom
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in visit.dom    # shown as text
    # the error hook, BokehJS, its log-level line and Bokeh's loader (all hashed in the CSP)
    assert visit.dom.count("<script>") == 4
    _assert_not_blank(visit.screenshot)


def test_comparison_page_opens(campaign: Path, tmp_path: Path) -> None:
    page = next(campaign.glob("compare-*.html"))
    visit = _visit(page, tmp_path, 1280, 2600)
    _assert_clean(visit)
    assert 'id="panel-cmp-path"' in visit.dom
    _assert_not_blank(visit.screenshot)
