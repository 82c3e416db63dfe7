"""Drive headless Chromium over the DevTools protocol on a pipe (no extra package, no port).

Chromium started with ``--remote-debugging-pipe`` reads commands on fd 3 and writes replies and
events on fd 4, each a JSON object ended by a NUL byte. :class:`Chromium` is one browser
process; :class:`Browser` opens one page on it, records its console messages, exceptions, log
entries (CSP violations) and network requests, evaluates expressions and takes screenshots.

The pages of one :class:`Chromium` are opened in turn in one tab of one browser context of its
own (not the default one), with the cache off: its renderer and the compiled BokehJS are reused,
about 1 s of CPU less per page than a fresh context each (bench/README.md). Each page starts
with an empty log, the default media and its own window size; a page's events are drained when
it is left (the tab goes to ``about:blank``), so none is counted for the next page.
"""

from __future__ import annotations

import base64
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--disable-extensions", "--disable-default-apps", "--no-pings",
         "--disable-domain-reliability", "--hide-scrollbars", "--remote-debugging-pipe")


@dataclass
class PageLog:
    """What the page did: console lines, uncaught exceptions, log entries, requested URLs."""

    console: list[str] = field(default_factory=list)
    exceptions: list[str] = field(default_factory=list)
    log: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)


class Chromium:
    """One headless Chromium process spoken to over the pipe; pages are :class:`Browser`
    objects on it (``with Chromium() as c: with Browser(900, 900, c) as b: ...``), one at a
    time, in its one tab (see the module docstring). Start one per test module and open every
    page on it: a Chromium start and a fresh renderer cost more CPU than a page."""

    def __init__(self) -> None:
        self._id = 0
        self._buf = b""
        self.logs: dict[str, PageLog] = {}       # per attached page session
        self._tab: tuple[str, str, str] | None = None   # context, target, session
        self.busy = False                        # a Browser is open on the tab

    def tab(self) -> tuple[str, str, str]:
        """The browser context, target and session of the pages' tab (made on first use)."""
        if self._tab is None:
            context = self.call("Target.createBrowserContext")["browserContextId"]
            target = self.call("Target.createTarget", {
                "url": "about:blank", "browserContextId": context})["targetId"]
            session = self.call("Target.attachToTarget",
                                {"targetId": target, "flatten": True})["sessionId"]
            for domain in ("Runtime", "Log", "Network", "Page"):
                self.call(f"{domain}.enable", session=session)
            self.call("Network.setCacheDisabled", {"cacheDisabled": True}, session=session)
            self._tab = (context, target, session)
        return self._tab

    def __enter__(self) -> Chromium:
        cmd_r, self._cmd_w = os.pipe()
        self._out_r, out_w = os.pipe()
        self._profile = tempfile.mkdtemp(prefix="cdp-profile-")

        def child() -> None:                   # the pipe ends become fds 3 and 4
            a, b = os.dup(cmd_r), os.dup(out_w)
            os.dup2(a, 3)
            os.dup2(b, 4)

        self._proc = subprocess.Popen(
            [str(CHROMIUM), *FLAGS, f"--user-data-dir={self._profile}", "about:blank"],
            preexec_fn=child, close_fds=False, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL)
        os.close(cmd_r)
        os.close(out_w)
        return self

    def __exit__(self, *exc: object) -> None:
        try:                                   # a clean exit reaps Chromium's own children
            if self._tab is not None:
                self.call("Target.closeTarget", {"targetId": self._tab[1]})
                self.call("Target.disposeBrowserContext", {"browserContextId": self._tab[0]})
            self.call("Browser.close", timeout=10.0)
            self._proc.wait(timeout=20)
        except (OSError, RuntimeError, TimeoutError, subprocess.TimeoutExpired):
            self._proc.kill()
            self._proc.wait(timeout=20)
        os.close(self._cmd_w)
        os.close(self._out_r)
        shutil.rmtree(self._profile, ignore_errors=True)

    # ----------------------------------------------------------------- protocol
    def _read(self, timeout: float) -> dict[str, Any] | None:
        deadline = time.monotonic() + timeout
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            ready, _, _ = select.select([self._out_r], [], [], left)
            if ready:
                chunk = os.read(self._out_r, 1 << 20)
                if not chunk:
                    raise RuntimeError("chromium closed the pipe")
                self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        message: dict[str, Any] = json.loads(raw)
        return message

    def _event(self, message: dict[str, Any]) -> None:
        log = self.logs.get(message.get("sessionId", ""))
        if log is None:                        # the browser's own, or a closed page's
            return
        method, params = message.get("method", ""), message.get("params", {})
        if method == "Runtime.consoleAPICalled":
            texts = [str(a.get("value", a.get("description", ""))) for a in params["args"]]
            log.console.append(f"{params['type']}: {' '.join(texts)}")
        elif method == "Runtime.exceptionThrown":
            log.exceptions.append(json.dumps(params["exceptionDetails"])[:500])
        elif method == "Log.entryAdded":
            entry = params["entry"]
            log.log.append(f"{entry['level']} {entry['source']}: {entry['text']}")
        elif method == "Network.requestWillBeSent":
            log.requests.append(params["request"]["url"])

    def call(self, method: str, params: dict[str, Any] | None = None,
             timeout: float = 60.0, session: str = "") -> dict[str, Any]:
        self._id += 1
        message: dict[str, Any] = {"id": self._id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._cmd_w, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._read(max(deadline - time.monotonic(), 0.01))
            if reply is None:
                raise TimeoutError(f"{method}: no reply in {timeout} s")
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                result: dict[str, Any] = reply.get("result", {})
                return result
            self._event(reply)

    def pump(self, seconds: float) -> None:
        """Collect events for ``seconds``."""
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            message = self._read(left)
            if message is not None:
                self._event(message)


class Browser:
    """One page (``with Browser(width, height, chromium) as b:``) in the tab of ``chromium``
    (a :class:`Chromium`; without one, a Chromium of its own for this page), with an empty log,
    a ``width`` x ``height`` window and screen media."""

    def __init__(self, width: int = 1400, height: int = 1000,
                 chromium: Chromium | None = None) -> None:
        self.width, self.height = width, height
        self._chromium = chromium
        self._own: Chromium | None = None
        self.log = PageLog()
        self._session = ""
        self.ready_at = 0.0                    # time.monotonic() when open() saw it ready

    def __enter__(self) -> Browser:
        if self._chromium is None:
            self._own = Chromium().__enter__()
            self._chromium = self._own
        c = self._chromium
        if c.busy:
            raise RuntimeError("one page at a time per Chromium")
        _, _, self._session = c.tab()
        c.busy = True
        c.logs[self._session] = self.log
        self._viewport(self.width, self.height)
        self.call("Emulation.setEmulatedMedia", {"media": ""})
        return self

    def __exit__(self, *exc: object) -> None:
        c = self._chromium
        assert c is not None
        try:                                   # leave the page: its late events land here
            if self._own is None:
                self.call("Page.navigate", {"url": "about:blank"})
                c.pump(0.1)
        finally:
            c.logs.pop(self._session, None)
            c.busy = False
            if self._own is not None:
                self._own.__exit__(*exc)

    def call(self, method: str, params: dict[str, Any] | None = None,
             timeout: float = 60.0) -> dict[str, Any]:
        """A command to this page's session."""
        assert self._chromium is not None
        return self._chromium.call(method, params, timeout, self._session)

    def pump(self, seconds: float) -> None:
        """Collect events for ``seconds``."""
        assert self._chromium is not None
        self._chromium.pump(seconds)

    # ----------------------------------------------------------------- page
    def open(self, path: Path, ready: str = "true", timeout: float = 60.0,
             settle: float = 0.5) -> None:
        """Navigate to ``path``, wait until the JS expression ``ready`` is true (polled every
        50 ms), then collect events for ``settle`` seconds; :attr:`ready_at` is when it was
        seen true (``time.monotonic``)."""
        self.call("Page.navigate", {"url": path.resolve().as_uri()})
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.pump(0.05)
            if self.eval(f"document.readyState === 'complete' && Boolean({ready})"):
                self.ready_at = time.monotonic()
                self.pump(settle)
                return
        raise TimeoutError(f"{path}: {ready} not true after {timeout} s")

    def watch_until(self, seconds_after_ready: float) -> None:
        """Collect events until ``seconds_after_ready`` have passed since the page was ready
        (at once if they have: the time spent on other checks meanwhile counts)."""
        self.pump(self.ready_at + seconds_after_ready - time.monotonic())

    def frames(self, count: int = 2) -> None:
        """Wait until the page has drawn ``count`` animation frames (layout done)."""
        self.eval(f"new Promise(r => {{ let n = {count}; const f = () => --n > 0 ? "
                  "requestAnimationFrame(f) : r(true); requestAnimationFrame(f); })")

    def _viewport(self, width: int, height: int) -> None:
        self.call("Emulation.setDeviceMetricsOverride",
                  {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False})

    def eval(self, expression: str) -> Any:
        reply = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                               "awaitPromise": True})
        if "exceptionDetails" in reply:
            raise RuntimeError(json.dumps(reply["exceptionDetails"])[:800])
        return reply["result"].get("value")

    def screenshot(self, path: Path, clip: dict[str, float] | None = None) -> bytes:
        """A PNG of the whole page, at most 16000 px tall (or of ``clip``: x, y, width, height
        in page pixels).

        The whole page: when it is no wider than the window, the window is made as tall as
        the page (same width, so the same layout) and its viewport captured, then set back:
        one render of the page. ``captureBeyondViewport`` costs Chromium about 3x the CPU on a
        tall page (bench/README.md, 2026-12-18 suitetime3); it is kept for clips and for a
        page wider than its window.
        """
        # optimizeForSpeed: a faster zlib level, the same pixels (PNG is lossless)
        params: dict[str, Any] = {"format": "png", "optimizeForSpeed": True}
        if clip is None:
            size = self.eval("[document.documentElement.scrollWidth, "
                             "document.documentElement.scrollHeight]")
            clip = {"x": 0, "y": 0, "width": size[0], "height": min(size[1], 16000)}
            if size[0] <= self.width:
                self._viewport(self.width, max(int(clip["height"]), self.height))
                try:
                    self.frames()
                    params["clip"] = {**clip, "scale": 1}
                    data = base64.b64decode(self.call("Page.captureScreenshot", params)["data"])
                finally:
                    self._viewport(self.width, self.height)
                    self.frames()
                path.write_bytes(data)
                return data
        params["captureBeyondViewport"] = True
        params["clip"] = {**clip, "scale": 1}
        data = base64.b64decode(self.call("Page.captureScreenshot", params)["data"])
        path.write_bytes(data)
        return data
