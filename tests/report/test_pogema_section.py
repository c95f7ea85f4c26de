"""exp-pogema's report section on synthetic runs: POGEMA's benchmark metrics with CIs beside
success and reward, P(D²CBRL-DQN better) per setting (targets × N) and over all, the per-agent
targets' summary as a README block, and the panels per setting."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from d2cbrl import metrics
from d2cbrl.report import build_report, page, readme
from d2cbrl.report.conditions import load_experiment
from d2cbrl.report.table import render_markdown
from report.synthetic_results import base_config, write_run, write_sweep

LEARNERS = {  # (algo, sharing) → quality of the synthetic runs
    ("idqn", True): 0.2,
    ("param_sharing", True): 0.25,
    ("shared_replay", True): 0.3,
    ("dqn_sh_cbr", True): 0.5,
    ("d2cbrl", True): 0.7,
    ("d2cbrl", False): 0.4,
}
SEEDS = (0, 1, 2)
POGEMA = {"env.kind": "pogema", "env.pogema.height": 8, "env.pogema.width": 8}


def _study(root: Path) -> Path:
    folder = root / "exp-pogema"
    configs = []
    for (algo, sharing), quality in LEARNERS.items():
        for targets in ("shared", "per_agent"):
            for n in (2, 3):
                for seed in SEEDS:
                    config = base_config(
                        algo=algo,
                        sharing=sharing,
                        seed=seed,
                        **POGEMA,
                        **{"env.pogema.targets": targets, "env.n_agents": n},
                    )
                    # D²CBRL-DQN worse than IDQN with per-agent targets at N = 3 only
                    q = (
                        0.1
                        if (algo, sharing, targets, n) == ("d2cbrl", True, "per_agent", 3)
                        else quality
                    )
                    write_run(folder, config, quality=q, team=True)
                    configs.append(config)
    write_sweep(folder, "exp-pogema", configs)
    return folder


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("pogema")
    _study(root / "results")
    build_report(root / "results", root / "out")
    return root / "results" / "exp-pogema", root / "out"


def test_the_summary_shows_the_benchmark_metrics_of_each_condition(built) -> None:
    folder, _ = built
    experiment = load_experiment(folder)
    table = page.table(experiment, "exp_pogema_table")
    assert table is not None
    metric_rows = [row[0] for row in table.rows if row[0]]
    assert metric_rows[:6] == [
        "Success Rate (%)",
        "ISR (%)",
        "CSR (%)",
        "SoC (steps)",
        "Makespan (steps)",
        "Conflicts / agent-episode",
    ]
    condition = next(
        c for c in experiment.conditions if c.label == "D²CBRL-DQN, per-agent targets, N=2"
    )
    runs = condition.runs
    expected_csr = np.mean([100 * metrics.average_benchmark(r.table).csr for r in runs])
    expected_soc = np.mean([metrics.average_benchmark(r.table).sum_of_costs for r in runs])
    rows = [dict(zip(table.data_header, d, strict=True)) for d in table.data]
    mean = {(r["condition"], r["metric"]): r["mean"] for r in rows}  # over seeds, in the CSV
    assert mean[(condition.label, "csr")] == pytest.approx(expected_csr)
    assert mean[(condition.label, "sum_of_costs")] == pytest.approx(expected_soc)
    # a run's mean ISR is its success rate: one row per agent in every episode
    assert mean[(condition.label, "isr")] == pytest.approx(mean[(condition.label, "success_rate")])
    conflicts = np.mean([np.mean(r.table["conflicts"]) for r in runs])
    assert mean[(condition.label, "conflicts")] == pytest.approx(conflicts)
    assert all(r["n_seeds"] == len(SEEDS) and r["iqm_ci_low"] is not None for r in rows)


def test_p_better_per_setting_and_over_all_and_over_the_per_agent_settings(built) -> None:
    folder, out = built
    experiment = load_experiment(folder)
    poi = page.table(experiment, "exp_pogema_poi")
    assert poi is not None
    settings = list(dict.fromkeys(row[0] for row in poi.rows if row[0]))
    assert settings == [
        "per-agent targets, N=2",
        "per-agent targets, N=3",
        "shared target, N=2",
        "shared target, N=3",
        "all 4 settings",
    ]
    versus = [row[1] for row in poi.rows[:5]]
    assert versus == [
        "IDQN",
        "DQN_Sh(CBR)",
        "D²CBRL-DQN (no sharing)",
        "Shared replay",
        "Parameter sharing",
    ]
    by = {(d[0], d[2].split(",")[0], d[3]): d[4] for d in poi.data}
    low = by[("per-agent targets, N=3", "IDQN", "success_rate")]
    high = by[("per-agent targets, N=2", "IDQN", "success_rate")]
    assert high > 0.5 > low
    per_agent = page.table(experiment, "exp_pogema_poi_per_agent")
    assert per_agent is not None
    assert {row[0] for row in per_agent.rows} == {"all 2 settings"}  # the rows over all only
    assert len(per_agent.rows) == 5
    overall = {(d[2], d[3]): d[4] for d in per_agent.data}
    assert overall[("IDQN", "success_rate")] == pytest.approx((low + high) / 2)
    found = readme.blocks_in((out / "readme_tables.md").read_text("utf-8"))
    assert {"exp-pogema-smoke", "exp-pogema-poi-smoke", "exp-pogema-poi-per-agent-smoke"} <= set(
        found
    )
    quoted = render_markdown(dataclasses.replace(per_agent, notes=()), title=False)
    assert found["exp-pogema-poi-per-agent-smoke"] == quoted  # its notes stay in the report
    assert "CSR (%)" in found["exp-pogema-smoke"].split("\n")[0]


def test_the_section_draws_success_reward_and_recovery_a_panel_per_setting(built) -> None:
    _, out = built
    names = {p.name for p in out.iterdir()}
    assert {"exp_pogema_success.png", "exp_pogema_reward.png", "exp_pogema_recovery.png"} <= names
    assert {"exp_pogema_table.md", "exp_pogema_poi.csv", "exp_pogema_poi_per_agent.md"} <= names
    report = (out / "report.md").read_text("utf-8")
    # the setting names POGEMA's map, not ShiftGrid's grid and obstacle count
    assert (
        "Setting: POGEMA map 8×8; density 0.3; targets per-agent, shared; agents N 2, 3; " in report
    )
    assert (
        "## POGEMA maps: shared and per-agent targets (beyond the paper) (`exp-pogema`)" in report
    )
