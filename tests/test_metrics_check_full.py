"""The paper check as CI runs it: every experiment simulated (seed 0), every claim checked.

Slow (about a minute on 2 cores): marked ``slow``; CI runs ``ductam-report check`` itself."""

from __future__ import annotations

import json

import pytest

from ductam_logs.metrics.claims import load_claims


@pytest.mark.slow
def test_check_without_paths_evaluates_every_claim(capsys) -> None:
    pytest.importorskip("ductam_logs.sim", reason="the simulator is not available")
    from ductam_logs.cli.main import main

    code = main(["check", "--json", "--jobs", "2"])
    doc = json.loads(capsys.readouterr().out)
    assert code == (1 if doc["failed"] else 0)
    assert [c["id"] for c in doc["claims"]] == [c.id for c in load_claims()]
    assert doc["errors"] == []
    # every claim but the set-up values the simulator does not record is evaluated
    unevaluated = {c["id"] for c in doc["claims"] if c["pass"] is None}
    assert unevaluated <= {"cart.payload", "drawer.payload"}, unevaluated
    assert doc["passed"] + doc["failed"] + doc["not_evaluated"] == len(doc["claims"])
