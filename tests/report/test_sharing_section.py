"""The exp-sharing section: Tables I/II style per coordinates, probability of improvement of
D²CBRL-DQN over each learner per setting, curves per setting (synthetic runs)."""

from pathlib import Path

import pytest

from d2cbrl.report import build_report
from d2cbrl.report.conditions import ALGO_LABELS, load_experiment
from d2cbrl.report.figures import ALGO_COLOURS
from d2cbrl.report.study_tables import improvement_table
from report.synthetic_results import base_config, write_run, write_sweep

LEARNERS = {
    ("idqn", True): 0.15,
    ("param_sharing", True): 0.3,
    ("shared_replay", True): 0.35,
    ("dqn_sh_cbr", True): 0.6,
    ("d2cbrl", True): 0.8,
    ("d2cbrl", False): 0.45,
}


def _exp_sharing(root: Path) -> Path:
    folder = root / "exp-sharing"
    configs = []
    for (algo, sharing), quality in LEARNERS.items():
        for coords in (True, False):
            for seed in (0, 1):
                config = base_config(
                    algo=algo, sharing=sharing, seed=seed, **{"env.global_coords": coords}
                )
                write_run(folder, config, quality=quality)
                configs.append(config)
    write_sweep(folder, "exp-sharing", configs)
    return folder


def test_every_algorithm_has_a_label_and_a_colour() -> None:
    from d2cbrl.config import ALGORITHMS

    assert set(ALGO_LABELS) == set(ALGORITHMS)
    assert {algo for algo, _ in ALGO_COLOURS} == set(ALGORITHMS)
    assert len(set(ALGO_COLOURS.values())) == len(ALGO_COLOURS)


def test_improvement_table_compares_d2cbrl_with_each_learner_per_setting(tmp_path: Path) -> None:
    experiment = load_experiment(_exp_sharing(tmp_path))
    table = improvement_table(experiment, "poi", "P")
    assert len(table.rows) == 3 * 5  # (two settings + both) × five other learners
    assert {row[0] for row in table.rows} == {"coords, N=2", "no coords, N=2", "all 2 settings"}
    assert table.group_starts == (0, 5, 10)
    versus = {row[1] for row in table.rows}
    assert versus == {
        "IDQN",
        "Parameter sharing",
        "Shared replay",
        "DQN_Sh(CBR)",
        "D²CBRL-DQN (no sharing)",
    }
    by = {(d[0], d[2], d[3]): d[4] for d in table.data}
    # The synthetic D²CBRL-DQN learns best: it beats IDQN on every pair of seeds.
    assert by[("no coords, N=2", "IDQN, no coords", "success_rate")] == pytest.approx(1.0)
    assert all(0.0 <= d[5] <= d[4] <= d[6] <= 1.0 for d in table.data)
    # Over both settings: the mean of the two settings' P(better), with "2 × (2 vs 2)" seeds.
    for versus in ("DQN_Sh(CBR)", "IDQN"):
        for metric in ("success_rate", "average_reward"):
            per_setting = [
                by[(setting, f"{versus}, {setting.split(',')[0]}", metric)]
                for setting in ("coords, N=2", "no coords, N=2")
            ]
            average = by[("all 2 settings", versus, metric)]
            assert average == pytest.approx(sum(per_setting) / 2)
    assert {row[2] for row in table.rows if row[0] == "all 2 settings"} == {"2 × (2 vs 2)"}


def test_report_writes_the_sharing_section(tmp_path: Path) -> None:
    _exp_sharing(tmp_path / "results")
    written = {p.name for p in build_report(tmp_path / "results", tmp_path / "out")}
    for name in ("exp_sharing_coords", "exp_sharing_nocoords", "exp_sharing_poi"):
        assert {f"{name}.md", f"{name}.csv", f"{name}.tex"} <= written
    for stem in ("coords_n2_reward", "nocoords_n2_success"):
        assert f"exp_sharing_{stem}.png" in written
    report = (tmp_path / "out" / "report.md").read_text()
    assert "Which sharing helps" in report and "Probability of improvement" in report


def test_the_readme_blocks_of_a_study_are_its_conditions_and_the_reports_poi(
    tmp_path: Path,
) -> None:
    """One row per condition (mean ± std over seeds), and the very P(better) table of the
    report, made once."""
    import numpy as np

    from d2cbrl.report import readme
    from d2cbrl.report.table import render_markdown

    _exp_sharing(tmp_path / "results")
    build_report(tmp_path / "results", tmp_path / "out", figures_too=False)
    found = readme.blocks_in((tmp_path / "out" / "readme_tables.md").read_text("utf-8"))
    assert list(found) == ["exp-sharing-smoke", "exp-sharing-poi-smoke"]
    experiment = load_experiment(tmp_path / "results" / "exp-sharing")
    rows = [
        [c.strip() for c in line.strip("|").split("|")]
        for line in found["exp-sharing-smoke"].splitlines()[2:]
    ]
    assert [r[0] for r in rows] == [c.label for c in experiment.conditions]
    first = experiment.conditions[0]
    success = [100 * run.summary["success_rate"] for run in first.runs]
    assert rows[0][1] == "2"  # seeds
    assert rows[0][2] == f"{np.mean(success):.1f} ± {np.std(success, ddof=1):.1f}"
    poi = improvement_table(experiment, "exp_sharing_poi", "")
    assert found["exp-sharing-poi-smoke"] == render_markdown(poi, title=False)
