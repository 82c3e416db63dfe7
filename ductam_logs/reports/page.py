"""The HTML page frame shared by trial, comparison and index pages: CSS, scripts, CSP.

Pages are one self-contained file: inline CSS, images as ``data:`` URIs, inline scripts only.
A Content-Security-Policy meta tag forbids every fetch (``default-src 'none'``; images only from
``data:``; scripts only those whose SHA-256 is listed), so even a string that slipped through
escaping could not load anything or run. A small error hook writes any script error into the
page (``#js-errors``) so a headless browser's ``--dump-dom`` shows it.
"""

from __future__ import annotations

import base64
import hashlib
from collections.abc import Sequence

from ductam_logs import __version__
from ductam_logs.reports.escape import esc

__all__ = ["SORT_SCRIPT", "page", "table"]

CSS = """
:root { --ink:#1b1f24; --mute:#5b6470; --line:#d7dce2; --pass:#1e7a3a; --fail:#b3261e;
        --na:#7a7f87; --warn:#8a5a00; --bg:#ffffff; --band:#f5f7fa; }
* { box-sizing: border-box; }
body { font: 14px/1.45 -apple-system, "Segoe UI", "DejaVu Sans", Arial, sans-serif;
       color: var(--ink); background: var(--bg); margin: 0 auto; max-width: 1880px;
       padding: 18px 26px 40px; }
.details-width, table, .box, p, details { max-width: 1200px; }
.table-wrap { overflow-x: auto; max-width: 100%; }
.headline { border: 1px solid var(--line); border-radius: 6px; padding: 10px 14px;
            background: var(--band); max-width: 1200px; }
.headline .facts { margin: 0 0 6px; font-size: 14px; }
.badge.ok { background: #e3f4e8; border-color: #8cc79c; }
.badge.warnb { background: #fff3d6; border-color: #e6c47a; color: var(--warn);
               text-decoration: none; }
section.panel { margin: 4px 0 16px; max-width: none; }
section.panel h4 { font-size: 13.5px; margin: 6px 0 2px; }
.bk-plot { width: 100%; }
p.caption { color: var(--mute); font-size: 12.5px; margin: 2px 0 0; max-width: none; }
.box.omitted ul { margin: 4px 0 0 18px; padding: 0; }
img.print-only { display: none; }
details > summary { font-size: 16px; font-weight: 600; color: var(--ink); margin: 12px 0 6px; }
@media (max-width: 1150px) {
  body { padding: 12px 10px 30px; }
  table.sortable { font-size: 11.5px; }
  table.sortable th, table.sortable td { padding: 3px 4px; }
  table.sortable td:first-child { white-space: normal; word-break: break-word; }
  table.sortable td.wrap, td.wrap { max-width: 160px; }
  td.notes { min-width: 8em; max-width: 16em; }
  td.nowrap, span.nowrap { white-space: normal; }
  th, td { overflow-wrap: anywhere; }
}
@media print {
  .screen-only { display: none !important; }
  img.print-only { display: block; width: 100%; height: auto; }
  body { max-width: none; padding: 0; }
  details { display: block; }
  section.panel { break-inside: avoid; }
}
h1 { font-size: 22px; margin: 4px 0 2px; word-break: break-all; }
h2 { font-size: 17px; margin: 26px 0 8px; border-bottom: 1px solid var(--line);
     padding-bottom: 3px; }
.sub { color: var(--mute); margin: 0 0 10px; }
table { border-collapse: collapse; margin: 6px 0 10px; font-size: 13px; }
th, td { border-bottom: 1px solid var(--line); padding: 4px 9px; text-align: left;
         vertical-align: top; }
th { background: var(--band); font-weight: 600; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; }
td.wrap { word-break: break-all; max-width: 420px; }
td.notes { min-width: 18em; max-width: 420px; overflow-wrap: anywhere; }
td.nowrap, span.nowrap { white-space: nowrap; }
.kv th { width: 170px; background: none; }
.pass { color: var(--pass); font-weight: 600; }
.fail { color: var(--fail); font-weight: 600; }
.gap { color: #8a5300; font-weight: 600; }
.na, .error { color: var(--na); }
.error { color: var(--fail); }
.warn { color: var(--warn); }
.box { border: 1px solid var(--line); border-radius: 4px; padding: 8px 12px; margin: 8px 0;
       background: var(--band); }
.box.warn { border-color: #e6c47a; background: #fff8e6; }
figure { margin: 12px 0 18px; }
figure img { max-width: 100%; height: auto; border: 1px solid var(--line);
             background: #fff; }
figcaption { color: var(--mute); font-size: 12.5px; margin-top: 3px; }
.badge { display: inline-block; padding: 1px 7px; border-radius: 9px; font-size: 12px;
         background: var(--band); border: 1px solid var(--line); margin-right: 4px; }
.badge.duct { background: #e4edfb; border-color: #9db8e6; }
.badge.quad { background: #fbe6e3; border-color: #e6a69d; }
table.sortable th { cursor: pointer; user-select: none; }
table.sortable td:first-child { white-space: nowrap; }
table.sortable th[aria-sort=ascending]::after { content: " \\25B2"; font-size: 10px; }
table.sortable th[aria-sort=descending]::after { content: " \\25BC"; font-size: 10px; }
#js-errors:empty { display: none; }
#js-errors { color: var(--fail); border: 1px solid var(--fail); padding: 6px; }
h3 { font-size: 15px; margin: 14px 0 4px; }
details summary { cursor: pointer; color: var(--mute); margin: 6px 0; }
footer { margin-top: 30px; color: var(--mute); font-size: 12px; }
"""

ERROR_HOOK = """
(function () {
  function note(msg) {
    var box = document.getElementById("js-errors");
    if (!box) { return; }
    var p = document.createElement("div"); p.textContent = String(msg); box.appendChild(p);
  }
  window.addEventListener("error", function (e) { note("error: " + (e.message || e.type)); }, true);
  window.addEventListener("unhandledrejection", function (e) { note("rejection: " + e.reason); });
  document.addEventListener("securitypolicyviolation", function (e) {
    note("csp: " + e.violatedDirective + " " + e.blockedURI); });
  document.addEventListener("DOMContentLoaded", function () {
    document.documentElement.setAttribute("data-ready", "1"); });
})();
"""

SORT_SCRIPT = """
(function () {
  function key(cell) {
    var v = cell.getAttribute("data-sort"); if (v === null) { v = cell.textContent.trim(); }
    var n = parseFloat(v); return (v !== "" && !isNaN(n) && isFinite(v)) ? n : v.toLowerCase();
  }
  document.querySelectorAll("table.sortable").forEach(function (table) {
    var heads = table.querySelectorAll("thead th");
    heads.forEach(function (th, col) {
      th.addEventListener("click", function () {
        var asc = th.getAttribute("aria-sort") !== "ascending";
        heads.forEach(function (h) { h.removeAttribute("aria-sort"); });
        th.setAttribute("aria-sort", asc ? "ascending" : "descending");
        var body = table.tBodies[0], rows = Array.prototype.slice.call(body.rows);
        rows.sort(function (a, b) {
          var x = key(a.cells[col]), y = key(b.cells[col]);
          if (typeof x !== typeof y) { x = String(x); y = String(y); }
          return (x < y ? -1 : x > y ? 1 : 0) * (asc ? 1 : -1);
        });
        rows.forEach(function (r) { body.appendChild(r); });
      });
    });
  });
  document.documentElement.setAttribute("data-sortable", "1");
})();
"""


def _sha256(script: str) -> str:
    return "'sha256-" + base64.b64encode(hashlib.sha256(script.encode()).digest()).decode() + "'"


def page(title: str, body: str, scripts: Sequence[str] = (),
         data_blocks: Sequence[str] = (), local_images: bool = False) -> str:
    """A complete HTML document. ``title`` is escaped here; ``body`` must already be safe HTML.

    ``scripts`` are extra inline scripts (this package's constants, BokehJS and Bokeh's loader:
    never file data), each allowed by its SHA-256. ``data_blocks`` are non-executed
    ``<script type="application/json">`` elements (file strings inside are JSON-escaped,
    ``<`` as ``\\u003c``), placed before the scripts. ``local_images``: images may also come
    from files beside the page (the campaign index's figures; ``img-src 'self'``), not only from
    ``data:`` URIs.
    """
    all_scripts = [ERROR_HOOK, *scripts]
    images = "data: 'self'" if local_images else "data:"
    csp = (f"default-src 'none'; img-src {images}; style-src 'unsafe-inline'; "
           f"script-src {' '.join(_sha256(s) for s in all_scripts)}; "
           "base-uri 'none'; form-action 'none'")
    head_script = f"<script>{ERROR_HOOK}</script>"
    tail = "".join(data_blocks) + "".join(f"<script>{s}</script>" for s in scripts)
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        f"<meta http-equiv=\"Content-Security-Policy\" content=\"{esc(csp)}\">\n"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
        "<meta name=\"referrer\" content=\"no-referrer\">\n"
        f"<title>{esc(title)}</title>\n<style>{CSS}</style>\n{head_script}\n</head>\n<body>\n"
        "<div id=\"js-errors\"></div>\n"
        f"{body}\n<footer>ductam-logs {esc(__version__)} &middot; self-contained report: no "
        f"network access needed.</footer>\n{tail}\n</body>\n</html>\n"
    )


def table(header: Sequence[str], rows: Sequence[Sequence[str]], css: str = "",
          numeric: Sequence[int] = (), table_id: str = "") -> str:
    """An HTML table. ``header`` is escaped; each cell of ``rows`` must already be safe HTML."""
    num = set(numeric)
    right = ' class="num"'

    def cls(i: int) -> str:
        return right if i in num else ""

    head = "".join(f"<th{cls(i)}>{esc(h)}</th>" for i, h in enumerate(header))
    body = "".join(
        "<tr>" + "".join(f"<td{cls(i)}>{c}</td>" for i, c in enumerate(row)) + "</tr>"
        for row in rows
    )
    attrs = (f' class="{esc(css)}"' if css else "") + (f' id="{esc(table_id)}"' if table_id else "")
    return f"<table{attrs}><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
