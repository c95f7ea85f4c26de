"""A declared page is what the report shows: a new study is one declaration; every table, figure
and claim reads the one tidy table; conditions are picked by their config fields."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from d2cbrl import catalog
from d2cbrl.catalog import Axis, Experiment
from d2cbrl.catalog.page import (
    SUMMARY_METRICS,
    ImprovementTable,
    MetricsTable,
    Page,
    SettingPanels,
    learner,
)
from d2cbrl.catalog.profiles import PAPER_LEARNERS
from d2cbrl.report import build_report, readme
from d2cbrl.report.conditions import find, load_experiment, matches
from d2cbrl.report.measures import METRICS
from report.synthetic_results import SEEDS, base_config, write_run, write_sweep

# A study nobody declared before: the three learners over two obstacle counts.
DENSITY = Experiment(
    name="exp-density",
    description="the three learners with 3 and 6 obstacles",
    axes=(PAPER_LEARNERS, Axis("n_obstacles", "env.n_obstacles", (3, 6))),
    profiles=catalog.PAPER_EXPERIMENTS["exp1-nocoords"].profiles,
    page=Page(
        title="Obstacle density",
        settings=("env.n_obstacles",),
        tables=(
            MetricsTable("exp_density_table", "Summary of `exp-density`", SUMMARY_METRICS),
            ImprovementTable("exp_density_poi", "P(better) per obstacle count"),
        ),
        figures=(
            SettingPanels(
                "exp_density_success",
                "success",
                caption="exp-density: success per episode",
                title="exp-density — success",
                ylabel="Success rate",
            ),
        ),
        readme_metrics=(),
    ),
)


def _density(folder: Path) -> Path:
    configs = [
        base_config(algo=algo, seed=seed, **{"env.n_obstacles": n})
        for algo in ("idqn", "dqn_sh_cbr", "d2cbrl")
        for n in (3, 6)
        for seed in SEEDS
    ]
    for config in configs:
        write_run(folder, config)
    write_sweep(folder, "exp-density", configs)
    return folder


def test_a_new_study_is_one_declaration(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(catalog.ALL_EXPERIMENTS, "exp-density", DENSITY)
    # readme.STUDIES is read from the catalog when the module is imported: declared in
    # catalog/studies.py, a study is there; declared in a test, it is added by hand
    monkeypatch.setattr(readme, "STUDIES", (*readme.STUDIES, "exp-density"))
    _density(tmp_path / "results" / "exp-density")
    written = {p.name for p in build_report(tmp_path / "results", tmp_path / "out")}
    assert {"exp_density_table.md", "exp_density_poi.csv", "exp_density_success.png"} <= written
    assert {"exp_density_adaptation.md", "exp_density_recovery.png"} <= written  # for all
    report = (tmp_path / "out" / "report.md").read_text(encoding="utf-8")
    assert "## Obstacle density (`exp-density`)" in report
    poi = (tmp_path / "out" / "exp_density_poi.md").read_text(encoding="utf-8")
    assert "env.n_obstacles=3" in poi and "all 2 settings" in poi  # compared per setting
    found = readme.blocks_in((tmp_path / "out" / "readme_tables.md").read_text("utf-8"))
    assert {"exp-density-smoke", "exp-density-poi-smoke"} <= set(found)


def test_undeclared_the_same_runs_get_the_generic_section(tmp_path: Path) -> None:
    _density(tmp_path / "results" / "exp-density")
    written = {p.name for p in build_report(tmp_path / "results", tmp_path / "out")}
    assert "exp_density_table.md" in written and "exp_density_poi.md" not in written
    report = (tmp_path / "out" / "report.md").read_text(encoding="utf-8")
    assert "## `exp-density`" in report


def test_the_long_table_is_every_measure_of_every_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(catalog.ALL_EXPERIMENTS, "exp-density", DENSITY)
    experiment = load_experiment(_density(tmp_path / "exp-density"))
    assert experiment.axes == ("algo", "env.n_obstacles")  # the declared axes' fields
    table = experiment.long_table()
    columns = ["condition", "algo", "env.n_obstacles", "seed", "metric", "value"]
    assert list(table.columns) == columns
    assert set(table["metric"]) <= set(METRICS)
    for condition in experiment.conditions:
        rows = table[(table["condition"] == condition.label) & (table["metric"] == "success_rate")]
        expected = [100 * run.summary["success_rate"] for run in condition.runs]
        assert list(rows["seed"]) == list(SEEDS)
        np.testing.assert_allclose(rows["value"], expected)
        assert condition.values("success_rate") == tuple(rows["value"])  # what tables read
    monkeypatch.delitem(catalog.ALL_EXPERIMENTS, "exp-density")
    undeclared = load_experiment(tmp_path / "exp-density")
    assert undeclared.axes == ("env.n_obstacles",)  # the fields its conditions differ in


def test_conditions_are_picked_by_their_config_fields(tmp_path: Path) -> None:
    for delta_zero in (0.0, 0.3):
        write_run(tmp_path / "exp2", base_config(algo="d2cbrl", **{"cbr.delta_zero": delta_zero}))
    conditions = load_experiment(tmp_path / "exp2").conditions
    on = find(conditions, learner("d2cbrl", where={"cbr.delta_zero": 0.1 + 0.2}))  # ≈ 0.3
    assert on is not None and on.value("cbr.delta_zero") == 0.3
    assert matches(on, {"env.n_agents": 2}) and not matches(on, {"sharing": False})
    assert find(conditions, learner("d2cbrl")) is None  # two match: not one
    assert find(conditions, learner("idqn")) is None and find(conditions, None) is None


def test_every_metric_a_page_declares_is_measured() -> None:
    """The catalog names metrics by id; each is one the report measures per run."""
    declared: set[str] = set()
    for experiment in catalog.ALL_EXPERIMENTS.values():
        page = experiment.page
        if page is None:
            continue
        declared |= set(page.readme_metrics or ())
        for entry in (*page.tables, *page.figures):
            declared |= set(getattr(entry, "metrics", ()))
            declared |= {m for m in [getattr(entry, "metric", None)] if m is not None}
            declared |= {claim.metric for claim in getattr(entry, "claims", ())}
            declared |= {cell.metric for cell in getattr(entry, "paper", None) or ()
                         if hasattr(cell, "metric")}  # fmt: skip
    assert "stored_kib" in declared and "sent_kib_bound" in declared
    assert declared <= set(METRICS)
