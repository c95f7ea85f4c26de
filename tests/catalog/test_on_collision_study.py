"""``exp-on-collision``: the two case-based learners × keep/distrust × Experiment 1's settings,
whose "keep" runs are Experiment 1's own (one id, one folder's files)."""

from __future__ import annotations

import pytest

from d2cbrl.catalog import experiment_runs


@pytest.mark.parametrize("profile", ["quick", "smoke", "paper"])
def test_keep_runs_are_experiment_1s_and_distrust_runs_differ_only_in_the_rule(
    profile: str,
) -> None:
    runs = experiment_runs("exp-on-collision", profile)
    settings = ("exp1-nocoords",) if profile == "paper" else ("exp1-coords", "exp1-nocoords")
    exp1 = {
        r.run_id: r.config
        for name in settings
        for r in experiment_runs(name, profile)
        if r.config.algo != "idqn"
    }
    keep = {r.run_id for r in runs if r.config.cbr.on_collision == "keep"}
    assert keep == set(exp1)
    distrust = [r for r in runs if r.config.cbr.on_collision == "distrust"]
    assert len(distrust) == len(keep) == len(runs) // 2
    for run in distrust:
        paired = run.config.replace(**{"cbr.on_collision": "keep"})
        assert paired.run_id() in exp1
    assert {r.seed for r in runs} == set(range({"paper": 5, "quick": 3, "smoke": 1}[profile]))
