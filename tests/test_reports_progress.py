"""Progress output: plain lines when not a terminal, a carriage-return bar on a TTY, quiet."""

from __future__ import annotations

import io

from ductam_logs.reports.progress import Progress


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_plain_lines_without_a_terminal() -> None:
    out = io.StringIO()
    bar = Progress(3, "report", stream=out)
    for name in ("a", "b", "c"):
        bar.step(name)
    bar.close()
    assert out.getvalue() == "[1/3] a ok\n[2/3] b ok\n[3/3] c ok\n"
    assert "\r" not in out.getvalue()


def test_bar_on_a_terminal_is_cleared_before_each_line() -> None:
    out = _Tty()
    bar = Progress(2, "campaign", stream=out, verbose=True)
    bar.step("first", "ok", "1.0 s")
    assert out.getvalue().endswith("1/2 0 s") and "\rcampaign [" in out.getvalue()
    bar.step("second", "error: bad")
    bar.close()
    text = out.getvalue()
    assert "[1/2] first ok\n    1.0 s\n" in text and "[2/2] second error: bad\n" in text
    assert text.count("\r\x1b[2K") == 1               # the bar was erased before line 2
    assert not text.endswith("s")                     # no bar left after the last item


def test_quiet_prints_nothing() -> None:
    out = _Tty()
    bar = Progress(2, quiet=True, stream=out)
    bar.step("a")
    bar.message("hello")
    bar.close()
    assert out.getvalue() == ""
