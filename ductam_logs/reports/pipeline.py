"""The per-trial pipeline of ``report``, ``campaign`` and ``demo``: metrics -> HTML -> Rerun.

The callers load the trial (:func:`ductam_logs.load`: the parsers layer, which this layer does
not import) and hand it to :func:`report_trial`, which measures it once
(:func:`~.metrics_bridge.assemble`), builds its panels once
(:func:`~.panels.paper.trial_panels`: the page and the ``.rrd`` show the same series), writes
the outputs asked for under the names of :mod:`.names`, and returns the report so that a
comparison page reuses the metrics (:func:`write_comparison`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path

from ductam_logs.atomic import write_text_atomic
from ductam_logs.errors import ReportError
from ductam_logs.forking import may_fork
from ductam_logs.model.trial import Trial
from ductam_logs.reports.comparison import render_comparison_html
from ductam_logs.reports.content import TrialReport
from ductam_logs.reports.escape import inside
from ductam_logs.reports.html import write_trial_html
from ductam_logs.reports.metrics_bridge import assemble
from ductam_logs.reports.names import Output, comparison_file, trial_file
from ductam_logs.reports.panels.clocks import own_clocks
from ductam_logs.reports.panels.model import PanelSet
from ductam_logs.reports.panels.paper import trial_panels
from ductam_logs.reports.rerun_rec import write_recording

__all__ = ["ReportedTrial", "report_trial", "write_comparison"]


@dataclass(frozen=True, eq=False)
class ReportedTrial:
    """One trial's report and the files written for it (in ``Output`` order)."""

    stem: str
    report: TrialReport
    outputs: tuple[Path, ...]


def report_trial(trial: Trial, out_dir: Path, stem: str, formats: Sequence[Output | str],
                 back_link: str | None = None, jobs: int = 1) -> ReportedTrial:
    """Measure ``trial`` and write ``<stem>.html`` and/or ``<stem>.rrd`` into ``out_dir``.

    ``jobs`` > 1 with both outputs: the ``.rrd`` is written by a forked process while this one
    writes the page (the same files; serially where ``fork`` is not available or threads run).

    Raises:
        ReportError: an output cannot be written (or rerun-sdk is missing for ``rerun``).
    """
    wanted = {Output(f) for f in formats}
    report = assemble(trial)
    panels = (trial_panels(report.trial, [(c.start_s, c.end_s) for c in report.contacts],
                           own_clocks(report.alignment))
              if wanted & {Output.HTML, Output.RERUN} else None)
    rrd_name = trial_file(stem, Output.RERUN)
    if jobs > 1 and wanted >= {Output.HTML, Output.RERUN} and may_fork():
        with _BackgroundRecording(report, out_dir, rrd_name, panels) as rrd:
            page = write_trial_html(report, out_dir, trial_file(stem, Output.HTML),
                                    back_link=back_link, panels=panels)
        return ReportedTrial(stem, report, (page, rrd.path()))
    outputs = []
    if Output.HTML in wanted:
        outputs.append(write_trial_html(report, out_dir, trial_file(stem, Output.HTML),
                                        back_link=back_link, panels=panels))
    if Output.RERUN in wanted:
        outputs.append(write_recording(report, out_dir, rrd_name, panels=panels))
    return ReportedTrial(stem, report, tuple(outputs))


class _BackgroundRecording:
    """``write_recording`` in a forked child (it inherits the report and panels: nothing is
    pickled on the way in); the child sends back the path or the exception it raised."""

    def __init__(self, report: TrialReport, out_dir: Path, name: str,
                 panels: PanelSet | None) -> None:
        self._args = (report, out_dir, name, panels)
        self._result: tuple[str, object] | None = None

    def __enter__(self) -> _BackgroundRecording:
        import multiprocessing as mp

        ctx = mp.get_context("fork")
        self._recv, send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_record_child, args=(send, *self._args), daemon=True)
        self._proc.start()
        send.close()
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            self._result = self._recv.recv()
        except EOFError:
            self._result = None
        finally:
            self._recv.close()
            self._proc.join()

    def path(self) -> Path:
        """The ``.rrd`` written; raises what the child raised."""
        if self._result is None:
            raise ReportError(self._args[1] / self._args[2], "the recording process ended "
                              f"without a result (exit code {self._proc.exitcode})")
        kind, value = self._result
        if kind == "error":
            assert isinstance(value, BaseException)
            raise value
        return Path(str(value))


def _record_child(send: Connection, report: TrialReport, out_dir: Path, name: str,
                  panels: PanelSet | None) -> None:
    try:
        send.send(("ok", str(write_recording(report, out_dir, name, panels=panels))))
    except Exception as err:  # handed to the parent, which raises it
        try:
            send.send(("error", err))
        except Exception:       # not picklable: its text
            send.send(("error", ReportError(out_dir / name, f"{type(err).__name__}: {err}")))
    finally:
        send.close()


def write_comparison(trials: Sequence[ReportedTrial], out_dir: Path, link: bool = True,
                     back_link: str | None = None, align_at: str = "start") -> Path:
    """``compare-<stems>.html`` of reported trials (their metrics reused, nothing recomputed);
    ``link``: link each trial to its ``<stem>.html``; ``align_at``: the overlays' t = 0
    (``start``, ``takeoff``, ``lap-start``, ``first-contact``)."""
    stems = [t.stem for t in trials]
    links: list[str | None] = [trial_file(s, Output.HTML) for s in stems] if link else []
    path = inside(out_dir, comparison_file(stems))
    return write_text_atomic(path, render_comparison_html([t.report for t in trials], links,
                                                          back_link=back_link,
                                                          align_at=align_at))
