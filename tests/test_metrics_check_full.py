"""The paper check as CI runs it: every experiment simulated (seeds 0-2), every claim checked.

The runs are the session's ``paper_runs`` (tests/conftest.py: ``run_experiments`` with the
experiments and seeds the command asks for, which the test asserts), so the README's blocks and
this check share one simulation; CI also runs ``ductam-report check`` itself, from scratch.
Marked ``slow``: the runs take about a minute on 2 cores."""

from __future__ import annotations

import json

import pytest

from ductam_logs.metrics.claims import load_claims


@pytest.mark.slow
def test_check_without_paths_evaluates_every_claim(capsys, paper_runs, monkeypatch) -> None:
    from ductam_logs import experiments
    from ductam_logs.cli.main import main

    asked = []

    def shared(experiments_=experiments.PAPER_EXPERIMENTS, seeds=(0,), **kwargs):
        asked.append((tuple(experiments_), tuple(seeds), kwargs["jobs"]))
        return paper_runs

    monkeypatch.setattr(experiments, "run_experiments", shared)
    code = main(["check", "--json", "--jobs", "2"])
    assert asked == [(experiments.PAPER_EXPERIMENTS, (0, 1, 2), 2)]   # what paper_runs holds
    assert sorted({r.seed for r in paper_runs}) == [0, 1, 2]
    doc = json.loads(capsys.readouterr().out)
    # known model gaps (claims.toml model_gap) are counted as failed but do not block
    assert code == (1 if doc["blocking"] else 0)
    gaps = {c["id"] for c in doc["claims"] if c["known_gap"]}
    assert doc["blocking"] == doc["failed"] - len(gaps) + doc["stale_gaps"]
    assert gaps <= {c.id for c in load_claims() if c.model_gap is not None}
    assert [c["id"] for c in doc["claims"]] == [c.id for c in load_claims()]
    assert doc["errors"] == []
    # every claim but the set-up values the simulator does not record is evaluated
    unevaluated = {c["id"] for c in doc["claims"] if c["pass"] is None}
    assert unevaluated <= {"cart.payload", "drawer.payload"}, unevaluated
    assert doc["passed"] + doc["failed"] + doc["not_evaluated"] == len(doc["claims"])
