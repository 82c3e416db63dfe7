"""The campaign's serial part kept small (issue 13): what the parent imports, the state file
serialized as the trials finish, the largest trials first. Speed itself is measured in
bench/campaign_scale.py, not here."""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
import report_trials as rt

from ductam_logs import __version__
from ductam_logs.atomic import write_text_atomic
from ductam_logs.campaign import (
    STATE_FILE,
    CampaignOptions,
    TrialOutcome,
    _load_state,
    _state_entry,
    _StateWriter,
    discover,
    run_campaign,
)
from ductam_logs.model.trial import Mode
from ductam_logs.reports.campaign_report import DEFAULT_GROUPING
from ductam_logs.reports.progress import Progress

ROOT = Path(__file__).resolve().parents[1]


def _save_state(out_dir: Path, outcomes: list[TrialOutcome]) -> None:
    """The state file as the campaign wrote it before it was serialized per outcome."""
    doc = {"tool_version": __version__, "trials": {o.key: _state_entry(o) for o in outcomes}}
    write_text_atomic(out_dir / STATE_FILE, json.dumps(doc, indent=1, sort_keys=True))


def _outcome(key: str, n: float) -> TrialOutcome:
    return TrialOutcome(
        key=key, path=f"/lab/{key}", ok=n > 0, name=f"näme {key}", task="figure8", mode="duct",
        error="" if n > 0 else "bad\u2028line", duration_s=n or None, passed=2, failed=1,
        metrics={"rmse": n, "label": "x", "none": None}, outputs=(f"{key}.html", "traces/x.npz"),
        seconds=n / 3, input_hash="ab" * 32, missing=("force",), variant="v", seed=3,
        setup=(("payload_kg", 3.87),), values={"a": {"b": [1, 2.5, None, {"c": "d"}]}, "e": []},
        tags={"pilot": "anna"}, parameters={"MPC_XY_VEL_MAX": "12.0"}, warnings=("w1",))


def test_state_writer_writes_what_json_dumps_writes(tmp_path: Path) -> None:
    outcomes = [_outcome(k, float(i)) for i, k in enumerate(["b-2", "a", "Z", "c\"q", "e"])]
    (tmp_path / "ref").mkdir()
    (tmp_path / "new").mkdir()
    writer = _StateWriter(tmp_path / "new")
    for ref_set in ([], outcomes[:2], outcomes):
        for o in ref_set:
            writer.add(o)
        _save_state(tmp_path / "ref", ref_set)
        writer.save(ref_set)
        text = (tmp_path / "new" / STATE_FILE).read_text(encoding="utf-8")
        assert text == (tmp_path / "ref" / STATE_FILE).read_text(encoding="utf-8")
        json.loads(text)
    # an outcome replaced by a new one for the same key is serialized again
    changed = [*outcomes[:4], _outcome("e", 9.0)]
    writer.save(changed)
    _save_state(tmp_path / "ref", changed)
    assert (tmp_path / "new" / STATE_FILE).read_bytes() == \
        (tmp_path / "ref" / STATE_FILE).read_bytes()
    assert _load_state(tmp_path / "new")["e"].duration_s == 9.0


def test_the_campaign_module_leaves_the_statistics_and_figures_unimported() -> None:
    code = ("import sys, ductam_logs.campaign, ductam_logs.cli.main; "
            "print(sorted(m for m in ('matplotlib', 'scipy.stats', 'scipy.signal', "
            "'ductam_logs.reports.campaign_report', 'ductam_logs.reports.campaign_figures') "
            "if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.stdout.strip() == "[]"
    assert CampaignOptions(Path("x")).group_by == DEFAULT_GROUPING


def test_the_largest_trials_are_processed_first(tmp_path: Path) -> None:
    root = tmp_path / "lab"
    for name, laps in (("a-short", 1), ("b-long", 4), ("c-mid", 2)):
        rt.write_trial_dir(rt.figure8(Mode.DUCT, laps=laps), root / name, formats=("ulog",))
    sizes = {t.key: sum(f.stat().st_size for f in t.files) for t in discover(root)}
    assert sizes["b-long"] > sizes["c-mid"] > sizes["a-short"]
    log = io.StringIO()
    result = run_campaign(root, CampaignOptions(tmp_path / "out", ("html",), jobs=1,
                                                compare=False),
                          Progress(3, stream=log))
    assert [o.ok for o in result.outcomes] == [True, True, True]
    assert [o.key for o in result.outcomes] == ["a-short", "b-long", "c-mid"]  # index order
    done_order = re.findall(r"^\[\d/3\] (\S+) ok$", log.getvalue(), flags=re.M)
    assert done_order == ["b-long", "c-mid", "a-short"]
    state = json.loads((tmp_path / "out" / STATE_FILE).read_text(encoding="utf-8"))
    assert sorted(state["trials"]) == ["a-short", "b-long", "c-mid"]


_IMPORTS_OF_A_TRIAL = """
import json, sys
from pathlib import Path
import ductam_logs.campaign as c
trials = c.discover(Path(sys.argv[1]))
modules = c._warm_modules(trials, ("html", "rerun"))
before = set(sys.modules)
if sys.argv[3] == "warm":
    c._warm_imports(modules)
warmed = set(sys.modules)
outcome = c.process_trial(trials[0], sys.argv[2], ("html", "rerun"))
print(json.dumps({"ok": outcome.ok, "modules": modules, "warm_up": sorted(warmed - before),
                  "trial": sorted(set(sys.modules) - warmed)}))
"""


def _imports_of_a_trial(root: Path, out: Path, warm: bool) -> dict[str, object]:
    done = subprocess.run([sys.executable, "-c", _IMPORTS_OF_A_TRIAL, str(root), str(out),
                           "warm" if warm else "cold"], capture_output=True, text=True,
                          check=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    doc: dict[str, object] = json.loads(done.stdout.strip().splitlines()[-1])
    assert doc["ok"] is True
    return doc


def test_the_parent_imports_before_forking_what_a_trial_imports(tmp_path: Path) -> None:
    """The libraries :func:`_warm_modules` lists are those a trial imports (none for nothing),
    and after them a trial imports none of those libraries' modules (the workers share them)."""
    root = tmp_path / "lab"
    rt.write_trial_dir(rt.figure8(Mode.DUCT), root / "f8", formats=("ulog", "csv", "mcap"))
    cold = _imports_of_a_trial(root, tmp_path / "cold", warm=False)
    libraries = [m for m in cold["modules"] if not m.startswith("ductam_logs.")]  # type: ignore[union-attr]
    assert {"rosbags.highlevel", "rerun"} <= set(libraries)
    assert not any(m.split(".")[0] == "pyulog" for m in cold["trial"])  # type: ignore[union-attr]  # our ULog reader
    heavy = {"scipy.signal", "scipy.stats", "scipy.spatial", "scipy.interpolate", "scipy.optimize"}
    assert heavy.isdisjoint(cold["trial"])  # type: ignore[arg-type]  # metrics/dsp.py needs none
    assert set(libraries) <= set(cold["trial"])  # type: ignore[arg-type]
    warm = _imports_of_a_trial(root, tmp_path / "warm", warm=True)
    assert heavy.isdisjoint(warm["warm_up"])  # type: ignore[arg-type]  # nor does the warm-up
    packages = {m.split(".")[0] for m in libraries}
    late = [m for m in warm["trial"] if m.split(".")[0] in packages  # type: ignore[union-attr]
            and m != "rosbags.usertypes"]  # made by a typestore for its types, not a file
    assert late == []
    assert len(warm["trial"]) < 20, warm["trial"]  # type: ignore[arg-type]


def test_the_warm_up_for_mocap_csv_trials_imports_no_scipy(tmp_path: Path) -> None:
    """A trial with a Vicon CSV has the parent import every CSV parser before the fork; the
    Motive one needs scipy.spatial only for Euler-angle exports, so imports it there."""
    root = tmp_path / "lab"
    rt.write_trial_dir(rt.cart(), root / "cart", formats=("ulog", "csv"))
    code = ("import sys; from pathlib import Path; import ductam_logs.campaign as c; "
            "m = c._warm_modules(c.discover(Path(sys.argv[1])), ('html',)); "
            "assert 'ductam_logs.parsers.csv.motive' in m, m; c._warm_imports(m); "
            "print(sorted(x for x in sys.modules if x.startswith('scipy.')))")
    done = subprocess.run([sys.executable, "-c", code, str(root)], capture_output=True,
                          text=True, check=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.stdout.strip() == "[]"


def test_hashing_beside_the_warm_up_gives_the_same_digests_and_leaves_one_thread(
        tmp_path: Path) -> None:
    import threading

    from ductam_logs.campaign import _hash_inputs, _pool_context, input_hash

    root = tmp_path / "lab"
    for name, laps in (("a", 1), ("b", 2)):
        rt.write_trial_dir(rt.figure8(Mode.DUCT, laps=laps), root / name, formats=("ulog",))
    trials = discover(root)
    serial = {t.key: input_hash(t, ("html",)) for t in trials}
    threads = threading.active_count()
    assert _hash_inputs(trials, ("html",)) == serial
    assert _hash_inputs(trials, ("html",), ("json", "no_such_module_here")) == serial
    assert threading.active_count() == threads  # the hashing thread is joined
    if threads == 1 and os.name == "posix":
        assert _pool_context().get_start_method() == "fork"


# --------------------------------------------------------------------------- the end, built as
# the results arrive: the same outputs as built from all the outcomes at the end
def _end_lab(root: Path) -> Path:
    """Two duct and two quad figure-8 trials (a comparison, box plots of two groups, an
    overlay), a rig and a trial that fails."""
    for name, mode, offset, laps in (("f8-duct-a", Mode.DUCT, 0.05, 1), ("f8-duct-b", Mode.DUCT,
                                                                          0.06, 2),
                                     ("f8-quad-a", Mode.QUAD, 0.075, 1),
                                     ("f8-quad-b", Mode.QUAD, 0.09, 2)):
        rt.write_trial_dir(rt.figure8(mode, offset_m=offset, laps=laps, name=name), root / name,
                           formats=("ulog", "csv"))
    rt.write_trial_dir(rt.rig(), root / "rig", formats=("ulog", "csv"))
    (root / "broken").mkdir(parents=True)
    (root / "broken" / "trial.toml").write_text('name = "broken"\n[[sources]]\n'
                                                'path = "missing.ulg"\n', encoding="utf-8")
    return root


def _tree(out: Path) -> dict[str, bytes]:
    """Every output file's bytes, but the state file (it records each trial's seconds)."""
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*"))
            if p.is_file() and p.name != STATE_FILE}


@pytest.fixture(scope="module")
def end_lab_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Any, Path]:
    """The lab of :func:`_end_lab` and its campaign in this process, ``jobs=1``: (the lab,
    the result, the output directory; not to be changed: copy it)."""
    base = tmp_path_factory.mktemp("end-lab")
    root = _end_lab(base / "lab")
    out = base / "out"
    return root, run_campaign(root, CampaignOptions(out, ("html",), jobs=1)), out


def test_the_end_built_as_results_arrive_is_the_end_built_at_once(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        end_lab_run: tuple[Path, Any, Path]) -> None:
    """The index, metric tables, check, statistics and figures are the same bytes whatever
    order the results arrive in (here: in the campaign's order, reversed, and shuffled), and
    the same as made from all the outcomes at once by the reports layer's own functions."""
    import random

    import ductam_logs.campaign as campaign
    from ductam_logs.reports.campaign_report import write_campaign_stats
    from ductam_logs.reports.index import write_check_json, write_index, write_metric_tables

    root, first, first_out = end_lab_run
    real = campaign.run_parallel

    def reordered(order: str) -> Any:
        def run(calls: Any, jobs: int, scheduler: str | None) -> Any:
            results = list(real(calls, jobs, scheduler))
            if order == "reversed":
                results.reverse()
            elif order == "shuffled":
                random.Random(7).shuffle(results)
            yield from results
        return run

    assert [o.ok for o in first.outcomes].count(False) == 1
    shutil.copytree(first_out, tmp_path / "out-as run")
    trees = {"as run": _tree(first_out)}
    for order in ("reversed", "shuffled"):
        monkeypatch.setattr(campaign, "run_parallel", reordered(order))
        out = tmp_path / f"out-{order}"
        result = run_campaign(root, CampaignOptions(out, ("html",), jobs=1))
        assert [o.ok for o in result.outcomes].count(False) == 1
        trees[order] = _tree(out)
    assert trees["reversed"] == trees["as run"]
    assert trees["shuffled"] == trees["as run"]
    # the whole end again from the outcomes alone, nothing made as they arrived
    whole = tmp_path / "out-as run"
    for name in ("index.html", "metrics.csv", "metrics.parquet", "check.json", "groups.csv"):
        (whole / name).unlink()
    shutil.rmtree(whole / "figures")
    write_metric_tables(whole, result.outcomes)
    check = campaign.campaign_check(result.outcomes)
    write_check_json(whole, check)
    import ductam_logs.reports.campaign_report as cr

    handed: list[str] = []
    real_render = cr.render

    def render(jobs: Any, workers: int = 1) -> Any:
        handed.extend(j.stem for j in jobs)
        return real_render(jobs, workers)

    monkeypatch.setattr(cr, "render", render)
    stats = write_campaign_stats(whole, result.outcomes)
    write_index(whole, result.outcomes, list(result.comparisons), check=check, stats=stats)
    assert _tree(whole) == trees["as run"]
    # the overlays (several axes each) are handed out first, the files listed as before
    assert handed[0].startswith("overlay-") and not handed[-1].startswith("overlay-")
    figures = [f.stem for f in stats.files if f.suffix == ".svg"]
    assert figures[-1].startswith("overlay-") and not figures[0].startswith("overlay-")


def test_the_end_parts_are_made_again_for_an_outcome_replaced_or_not_added(
        tmp_path: Path) -> None:
    from ductam_logs.campaign import _EndBuilder, outcome_observations
    from ductam_logs.reports.index import index_row, metric_row

    outcomes = [_outcome(k, float(i)) for i, k in enumerate(["b", "a", "c"])]
    builder = _EndBuilder(tmp_path, {})
    for o in reversed(outcomes[:2]):
        builder.add(o)
    replaced = replace(outcomes[0], name="renamed")      # same key, a new outcome
    ordered = [replaced, *outcomes[1:]]
    parts = builder.parts(ordered)
    assert [p.index_row for p in parts] == [index_row(o) for o in ordered]
    assert "renamed" in parts[0].index_row
    assert [p.metric_row for p in parts] == [metric_row(o) for o in ordered]
    assert [p.observations for p in parts] == [outcome_observations(o) for o in ordered]
    assert [p.trace.problem != "" for p in parts] == [False, True, True]  # no such trace file
    assert parts[0].trace.problem == ""      # not ok (n = 0): no trace looked for


def test_figures_drawn_after_the_warm_up_are_the_same_bytes(tmp_path: Path) -> None:
    """What the campaign's parent draws while its trials run, so that the processes that
    draw the figures inherit matplotlib's backends and fonts loaded, changes no figure."""
    code = """
import sys
from pathlib import Path
import numpy as np
from ductam_logs.reports.campaign_figures import metric_figure_jobs, write_job
from ductam_logs.reports.campaign_report import warm_up_figures
from ductam_logs.reports.campaign_tables import KEY_METRICS

class Groups:
    groups = ("cart/duct", "cart/quad", "rig/duct")
    def metric_values(self, name, metric):
        return np.linspace(0.1, 2.0, 5) * (1 + len(name))

if sys.argv[2] == "warm":
    warm_up_figures()
for job in metric_figure_jobs(Path(sys.argv[1]), Groups(), KEY_METRICS[:2]):
    write_job(job)
"""
    for how in ("cold", "warm"):
        subprocess.run([sys.executable, "-c", code, str(tmp_path / how), how], check=True,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    cold, warm = _tree(tmp_path / "cold"), _tree(tmp_path / "warm")
    assert len(cold) == 6 and cold == warm          # 2 figures x (pdf, svg, stamp)


_END_ELSEWHERE = """
import json, os, shutil, sys, time
from pathlib import Path
import ductam_logs.campaign as c

root, out = Path(sys.argv[1]), Path(sys.argv[2])
parent = os.getpid()
real_write_end = c._write_end

def spy(out_dir, *args, **kwargs):
    with (out_dir.parent / "end-pids").open("a") as fh:
        fh.write(f"{out_dir.name} {'parent' if os.getpid() == parent else 'child'}\\n")
    if os.getpid() != parent and out_dir.name == "out":
        # the campaign's pool shuts down while this process makes the end, not after it
        closed = out_dir.parent / "pool-closed"
        deadline = time.monotonic() + 120.0
        while not closed.exists() and time.monotonic() < deadline:
            time.sleep(0.01)
        (out_dir.parent / "pool-at-end").write_text("closed" if closed.exists() else "open")
    if os.getpid() != parent and out_dir.name == "fails":
        raise RuntimeError("the end failed in its process")
    return real_write_end(out_dir, *args, **kwargs)

def summary(r):
    return [r.check_passed, r.check_failed, r.check_known_gaps, r.check_blocking,
            r.stats.used, r.stats.skipped, list(r.stats.warnings),
            [o.stem for o in r.stats.overlays], [Path(f).name for f in r.stats.files]]

real_run_parallel = c.run_parallel

def run_parallel(*args, **kwargs):
    try:
        yield from real_run_parallel(*args, **kwargs)
    finally:                       # the pool shut down, its workers joined
        (out.parent / "pool-closed").write_text("")

c._write_end = spy
c.run_parallel = run_parallel
r = c.run_campaign(root, c.CampaignOptions(out, ("html",), jobs=2))
docs = {"run": [summary(r), [o.key for o in r.outcomes], r.errors, Path(r.index).name]}
# the end again from these outcomes, its process dying at once or failing: made here
END = ("index.html", "metrics.csv", "metrics.parquet", "check.json", "groups.csv",
       "comparisons.csv", "parameters.csv", "tables", "figures")
real_server = c._end_server
meanwhile = []
for how in ("dies", "fails"):
    again = out.parent / how
    shutil.copytree(out, again)
    for name in END:
        p = again / name
        shutil.rmtree(p) if p.is_dir() else p.unlink()
    c._end_server = (lambda *args: os._exit(3)) if how == "dies" else real_server
    end = c._ForkedEnd(again, {})
    for o in r.outcomes:
        end.add(o)
    done = end.finish(r.outcomes, [again / Path(p).name for p in r.comparisons],
                      c.CampaignOptions(again, ("html",), jobs=2),
                      meanwhile=lambda: meanwhile.append(how))
    docs[how] = [done.passed, done.failed, done.known_gaps, done.blocking, done.stats.used,
                 done.stats.skipped, list(done.stats.warnings),
                 [o.stem for o in done.stats.overlays], [Path(f).name for f in done.stats.files]]
docs["meanwhile"] = meanwhile
print(json.dumps(docs))
"""


def test_the_end_made_in_its_own_process_is_the_same_bytes(
        tmp_path: Path, end_lab_run: tuple[Path, Any, Path]) -> None:
    """With local workers the end is made in a process forked at the start (_ForkedEnd): the
    same files and the same result as made in one process; when that process dies or fails,
    the parent makes the end itself, the same again. The campaign shuts its pool down once the
    end's process has the request, while it makes the end (the end's process waits here for
    the pool to close: it would wait in vain if the parent closed it after the reply); the
    ``meanwhile`` of ``finish`` is called once also when the process is dead or fails. The
    forked runs are in a fresh interpreter: the end is forked only from a single-threaded
    process (a pytest-xdist worker has threads, so here the campaign makes its end in this
    process)."""
    root, one, one_out = end_lab_run
    base = _tree(one_out)
    assert len(base) > 20 and any(k.startswith("figures/") for k in base)
    work = tmp_path / "forked"
    done = subprocess.run([sys.executable, "-c", _END_ELSEWHERE, str(root), str(work / "out")],
                          capture_output=True, text=True, timeout=600, check=False,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr[-3000:]
    docs = json.loads(done.stdout.strip().splitlines()[-1])
    # which process made each end: the end's own (the campaign), the parent after the
    # process died, the end's own and then the parent after it failed
    assert (work / "end-pids").read_text().split("\n")[:-1] == [
        "out child", "dies parent", "fails child", "fails parent"]
    for how in ("out", "dies", "fails"):
        assert _tree(work / how) == base, how
    expected = [one.check_passed, one.check_failed, one.check_known_gaps, one.check_blocking,
                one.stats.used, one.stats.skipped, list(one.stats.warnings),
                [o.stem for o in one.stats.overlays], [f.name for f in one.stats.files]]
    assert docs["run"] == [expected, [o.key for o in one.outcomes], one.errors, "index.html"]
    assert docs["dies"] == expected and docs["fails"] == expected
    assert (work / "pool-at-end").read_text() == "closed"
    assert docs["meanwhile"] == ["dies", "fails"]


def test_the_statistics_unpickle_without_scipy() -> None:
    """The campaign's parent unpickles the statistics its end's process made: the modules of
    their classes import no scipy (scipy.special is imported at the first t interval)."""
    code = ("import sys, ductam_logs.reports.campaign_stats, "
            "ductam_logs.reports.campaign_overlays, ductam_logs.reports.campaign_figures; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('scipy', 'matplotlib')))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.stdout.strip() == "[]"


class _StateAtEachStep(Progress):
    """A progress bar that reads the campaign's state file at every finished trial."""

    def __init__(self, total: int, state: Path) -> None:
        super().__init__(total, quiet=True)
        self._state = state
        self.seen: list[list[str]] = []

    def step(self, name: str, status: str = "ok", detail: str = "") -> None:
        try:
            trials = json.loads(self._state.read_text(encoding="utf-8"))["trials"]
        except FileNotFoundError:
            trials = {}
        self.seen.append(sorted(trials))
        super().step(name, status, detail)


def test_the_first_finished_trial_is_saved_at_once(tmp_path: Path) -> None:
    """A kill after the first trial keeps it for the re-run, however fast the trials are (the
    state is rewritten at most once per STATE_SAVE_INTERVAL_S after that first one)."""
    root = tmp_path / "lab"
    for name in ("a", "b", "c"):
        rt.write_trial_dir(rt.figure8(Mode.DUCT, laps=1), root / name, formats=("ulog",))
    bar = _StateAtEachStep(3, tmp_path / "out" / STATE_FILE)
    run_campaign(root, CampaignOptions(tmp_path / "out", ("html",), jobs=1, compare=False),
                 bar)
    first = bar.seen[1]
    assert len(first) == 1 and bar.seen[0] == []
