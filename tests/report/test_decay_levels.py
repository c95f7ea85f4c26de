"""Fig. 5 beside the other δ⁰ of its setting: Experiment 1 without coordinates is exp2's
setting at δ⁰ = 0.1, and the report shows its case learners between exp2's 0 and 0.3."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from d2cbrl.report import build_report, page, readme
from d2cbrl.report.conditions import load_experiment, load_results
from d2cbrl.report.table import Table


def _by_label(table: Table) -> dict[str, list[str]]:
    rows: dict[str, list[str]] = {}
    metric = ""
    for row in table.rows:
        metric = row[0] or metric
        if metric == "Success Rate (%)":
            rows.setdefault(row[1], list(row))
    return rows


def _with_a_study(results_dir: Path, tmp_path: Path) -> Path:
    """Experiments 1 (no coordinates) and 2 in ``tmp_path``, and a study ``exp-copy`` that
    holds copies of Experiment 1's runs (named by its folder: no sweep.json); its folder."""
    for name in ("exp2", "exp1-nocoords"):
        shutil.copytree(results_dir / name, tmp_path / name)
    study = tmp_path / "exp-copy"
    shutil.copytree(results_dir / "exp1-nocoords", study)
    (study / "sweep.json").unlink(missing_ok=True)
    return study


def _levels(results: Path) -> Table:
    found = load_results(results)
    exp2 = next(e for e in found if e.name == "exp2")
    table = page.table(exp2, "fig5_levels", found)
    assert table is not None
    return table


def _d2cbrl_runs(experiment: Path) -> list[Path]:
    d2 = next(c for c in load_experiment(experiment).conditions if c.algo == "d2cbrl")
    assert len(d2.runs) > 1
    return [run.path for run in d2.runs]


def test_exp1_nocoords_case_learners_join_as_delta_zero_0_1(results_dir: Path) -> None:
    table = _levels(results_dir)
    labels = list(_by_label(table))
    assert labels == [
        "DQN_Sh(CBR), δ⁰=0 (exp2)",
        "DQN_Sh(CBR), δ⁰=0.1 (exp1-nocoords)",
        "DQN_Sh(CBR), δ⁰=0.3 (exp2)",
        "D²CBRL-DQN, δ⁰=0 (exp2)",
        "D²CBRL-DQN, δ⁰=0.1 (exp1-nocoords)",
        "D²CBRL-DQN, δ⁰=0.3 (exp2)",
    ]  # no IDQN (no case memory), nothing of exp1-coords (another setting), nor of exp3
    nocoords = load_experiment(results_dir / "exp1-nocoords")
    d2 = next(c for c in nocoords.conditions if c.algo == "d2cbrl")
    success = [100 * run.summary["success_rate"] for run in d2.runs]
    row = _by_label(table)["D²CBRL-DQN, δ⁰=0.1 (exp1-nocoords)"]
    assert row[2] == str(len(d2.runs))
    assert row[3] == f"{np.mean(success):.2f} ± {np.std(success, ddof=1):.1f}"


def test_a_condition_held_by_two_experiments_is_one_row_naming_both(
    results_dir: Path, tmp_path: Path
) -> None:
    _with_a_study(results_dir, tmp_path)
    labels = list(_by_label(_levels(tmp_path)))
    assert labels == [
        "DQN_Sh(CBR), δ⁰=0 (exp2)",
        "DQN_Sh(CBR), δ⁰=0.1 (exp1-nocoords, exp-copy)",  # the paper's experiment first
        "DQN_Sh(CBR), δ⁰=0.3 (exp2)",
        "D²CBRL-DQN, δ⁰=0 (exp2)",
        "D²CBRL-DQN, δ⁰=0.1 (exp1-nocoords, exp-copy)",
        "D²CBRL-DQN, δ⁰=0.3 (exp2)",
    ]


def test_a_study_holding_some_of_a_conditions_runs_adds_no_row(
    results_dir: Path, tmp_path: Path
) -> None:
    study = _with_a_study(results_dir, tmp_path)
    for run in _d2cbrl_runs(study)[1:]:  # the same setting, fewer seeds: a subset of Exp. 1's
        shutil.rmtree(run)
    labels = list(_by_label(_levels(tmp_path)))
    assert "D²CBRL-DQN, δ⁰=0.1 (exp1-nocoords)" in labels  # all its seeds, in one row
    assert not any("D²CBRL-DQN" in label and "exp-copy" in label for label in labels)
    assert "DQN_Sh(CBR), δ⁰=0.1 (exp1-nocoords, exp-copy)" in labels


def test_a_study_with_more_runs_of_a_condition_has_its_own_row(
    results_dir: Path, tmp_path: Path
) -> None:
    _with_a_study(results_dir, tmp_path)
    runs = _d2cbrl_runs(tmp_path / "exp1-nocoords")
    shutil.rmtree(runs[0])  # Experiment 1 lacks a seed the study holds
    rows = _by_label(_levels(tmp_path))
    assert rows["D²CBRL-DQN, δ⁰=0.1 (exp-copy)"][2] == str(len(runs))
    assert "D²CBRL-DQN, δ⁰=0.1 (exp1-nocoords)" not in rows  # a subset of the study's runs


def test_no_other_level_gives_no_table(results_dir: Path) -> None:
    exp2 = load_experiment(results_dir / "exp2")
    assert page.table(exp2, "fig5_levels", [exp2]) is None


@pytest.mark.parametrize("with_exp1", [True, False])
def test_the_report_writes_the_levels_only_with_exp1(
    results_dir: Path, tmp_path: Path, with_exp1: bool
) -> None:
    source = results_dir if with_exp1 else results_dir / "exp2"
    build_report(source, tmp_path / "out", figures_too=False)
    assert (tmp_path / "out" / "fig5_levels.md").exists() == with_exp1
    found = readme.blocks_in((tmp_path / "out" / "readme_tables.md").read_text("utf-8"))
    assert ("fig5-levels-smoke" in found) == with_exp1
