"""P(D²CBRL-DQN better) in the team-size and shift-kind studies: per setting — a team size,
a shift schedule (a config field, not a condition-key field) — and over all settings."""

from pathlib import Path

import pytest

from d2cbrl.report import build_report, page, readme
from d2cbrl.report.conditions import load_experiment
from d2cbrl.report.table import render_markdown
from report.synthetic_results import SEEDS, base_config, write_run, write_sweep

ALGOS = {"idqn": 0.2, "dqn_sh_cbr": 0.5, "d2cbrl": 0.7}
SCHEDULES = ("target_only", "obstacles_only")


def _study(root: Path, name: str, field: str, values: tuple[object, ...]) -> Path:
    folder = root / name
    configs = []
    for algo, quality in ALGOS.items():
        for i, value in enumerate(values):
            for seed in SEEDS:
                config = base_config(algo=algo, seed=seed, **{field: value})
                # D²CBRL-DQN worse than IDQN in the second setting only
                q = 0.1 if (algo == "d2cbrl" and i == 1) else quality
                write_run(folder, config, quality=q)
                configs.append(config)
    write_sweep(folder, name, configs)
    return folder


def test_exp_shifts_compares_per_shift_schedule_then_over_all(tmp_path: Path) -> None:
    experiment = load_experiment(_study(tmp_path, "exp-shifts", "env.shift_schedule", SCHEDULES))
    table = page.table(experiment, "exp_shifts_poi")
    assert table is not None and table.name == "exp_shifts_poi"
    settings = [row[0] for row in table.rows]
    assert settings == ["obstacles only"] * 2 + ["target only"] * 2 + ["all 2 settings"] * 2
    assert [row[1] for row in table.rows] == ["IDQN", "DQN_Sh(CBR)"] * 3
    by = {(d[0], d[2], d[3]): d[4] for d in table.data}
    target = by[("target only", "IDQN, env.shift_schedule=target_only", "success_rate")]
    obstacles = by[("obstacles only", "IDQN, env.shift_schedule=obstacles_only", "success_rate")]
    assert target > 0.5 > obstacles  # better where it learns well, worse where it does not
    assert by[("all 2 settings", "IDQN", "success_rate")] == pytest.approx((target + obstacles) / 2)


def test_exp_scale_poi_is_in_the_report_and_the_readme_blocks(tmp_path: Path) -> None:
    _study(tmp_path / "results", "exp-scale", "env.n_agents", (2, 3))
    written = {p.name for p in build_report(tmp_path / "results", tmp_path / "out")}
    assert {"exp_scale_table.md", "exp_scale_poi.md", "exp_scale_poi.csv"} <= written
    report = (tmp_path / "out" / "report.md").read_text()
    assert "## Team size (`exp-scale`)" in report
    found = readme.blocks_in((tmp_path / "out" / "readme_tables.md").read_text("utf-8"))
    assert list(found) == ["exp-scale-smoke", "exp-scale-poi-smoke"]
    experiment = load_experiment(tmp_path / "results" / "exp-scale")
    poi = page.table(experiment, "exp_scale_poi")
    assert poi is not None
    assert found["exp-scale-poi-smoke"] == render_markdown(poi, title=False)
    assert {row[0] for row in poi.rows} == {"N=2", "N=3", "all 2 settings"}


def test_exp_shifts_curves_have_a_panel_per_schedule_and_a_line_per_learner(
    tmp_path: Path,
) -> None:
    from d2cbrl.report.figures import panels_figure
    from d2cbrl.report.study_tables import setting_of

    experiment = load_experiment(_study(tmp_path, "exp-shifts", "env.shift_schedule", SCHEDULES))
    panels: dict[str, list] = {}
    for c in experiment.conditions:
        panels.setdefault(setting_of(c, ("env.shift_schedule",)), []).append(c)
    fig = panels_figure(panels, "success", title="t", ylabel="Success rate")
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in shown] == ["obstacles only", "target only"]
    for ax in shown:  # three learners, each in its own colour, the same in both panels
        curves = [line for line in ax.get_lines() if line.get_linestyle() != "--"]
        assert len(curves) == 3
    colours = [[line.get_color() for line in ax.get_lines()][:3] for ax in shown]
    assert colours[0] == colours[1] and len(set(colours[0])) == 3
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend[:3] == ["IDQN", "DQN_Sh(CBR)", "D²CBRL-DQN"]
    # The ± 1 std bands of a success rate stay within [0, 1].
    bands = [p.vertices[:, 1] for ax in shown for c in ax.collections for p in c.get_paths()]
    assert bands and all(0.0 <= y.min() and y.max() <= 1.0 for y in bands)


def test_exp_scale_report_draws_its_panels(tmp_path: Path) -> None:
    _study(tmp_path / "results", "exp-scale", "env.n_agents", (2, 3, 4))
    written = {p.name for p in build_report(tmp_path / "results", tmp_path / "out")}
    assert {"exp_scale_success.png", "exp_scale_reward.png", "exp_scale_success.pdf"} <= written
    assert "exp_scale_recovery.png" in written  # recovery per shift, a panel per N too


def test_recovery_panels_have_a_line_per_learner_in_each_setting(tmp_path: Path) -> None:
    from d2cbrl.report.figures import recovery_panels_figure
    from d2cbrl.report.study_tables import setting_of

    experiment = load_experiment(_study(tmp_path, "exp-scale", "env.n_agents", (2, 3, 4)))
    panels: dict[str, list] = {}
    for c in experiment.conditions:
        panels.setdefault(setting_of(c, ("env.n_agents",)), []).append(c)
    fig = recovery_panels_figure(panels, "recovery")
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in shown] == ["N=2", "N=3", "N=4"]
    assert len(fig.axes) == 4 and not fig.axes[3].get_visible()  # 2 × 2, the last one empty
    for ax in shown:
        assert len([line for line in ax.get_lines() if line.get_marker() == "o"]) == 3
    legend = sorted(t.get_text() for t in fig.legends[0].get_texts())  # once, not per panel
    assert legend == sorted(
        [
            "IDQN",
            "DQN_Sh(CBR)",
            "D²CBRL-DQN",
            "never recovered (layout length)",
            "earliest (window)",
        ]
    )
