"""Tables: our numbers equal hand-computed aggregates of the runs' summaries, the paper's
numbers sit beside them, and the three formats parse."""

from __future__ import annotations

import csv
import io
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from d2cbrl import episodes, metrics
from d2cbrl.catalog import paper
from d2cbrl.report import build_report, page, stats
from d2cbrl.report.cells import CSV_COLUMNS
from d2cbrl.report.claims import Evidence, verdict
from d2cbrl.report.conditions import Condition, load_experiment
from d2cbrl.report.table import Table, latex_escape, render_csv, render_latex, render_markdown
from report.synthetic_results import EXP3_G, EXP3_N, base_config, write_run


def _summaries(condition: Condition, key: str) -> list[float]:
    """The seeds' values straight from their summary.json files."""
    return [json.loads((r.path / "summary.json").read_text())[key] for r in condition.runs]


def _csv_rows(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(path.read_text())))


def _md_rows(path: Path) -> list[list[str]]:
    lines = [line for line in path.read_text().splitlines() if line.startswith("|")]
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in lines[2:]]


def test_table1_values_are_mean_std_and_iqm_of_the_seeds(built: tuple[Path, list[Path]]) -> None:
    out, _ = built
    rows = _csv_rows(out / "table1.csv")
    exp = load_experiment(Path(_results_of(out)) / "exp1-coords")
    for condition in exp.conditions:
        for key, scale in (
            ("average_reward", 1.0),
            ("average_steps_to_convergence", 1.0),
            ("success_rate", 100.0),
        ):
            values = np.array(_summaries(condition, key)) * scale
            (row,) = [r for r in rows if r["metric"] == key and r["algo"] == condition.algo]
            assert float(row["mean"]) == pytest.approx(np.mean(values), abs=1e-12)
            assert float(row["std"]) == pytest.approx(np.std(values, ddof=1), abs=1e-12)
            assert float(row["iqm"]) == pytest.approx(np.mean(values), abs=1e-12)  # n = 2
            assert float(row["iqm_ci_low"]) <= float(row["iqm"]) <= float(row["iqm_ci_high"])
            assert row["n_seeds"] == "2" and row["seeds"] == "0 1"
        lengths = [
            np.mean(
                [int(r["length"]) for r in episodes.read_episodes_csv(run.path / "episodes.csv")]
            )
            for run in condition.runs
        ]
        (row,) = [
            r
            for r in rows
            if r["metric"] == "average_episode_length" and r["algo"] == condition.algo
        ]
        assert float(row["mean"]) == pytest.approx(np.mean(lengths), abs=1e-12)


def _results_of(out: Path) -> str:
    """The results folder a built report came from (its report.md names it)."""
    match = re.search(r"Results folder: `([^`]+)`", (out / "report.md").read_text())
    assert match is not None
    return match.group(1)


def test_markdown_shows_ours_and_the_papers_numbers(built: tuple[Path, list[Path]]) -> None:
    out, _ = built
    exp = load_experiment(Path(_results_of(out)) / "exp1-coords")
    d2 = exp.conditions[-1]
    reward = _summaries(d2, "average_reward")
    mean, std = np.mean(reward), np.std(reward, ddof=1)
    rows = _md_rows(out / "table1.md")
    assert [r[0] for r in rows[:3]] == ["Avg Reward", "", ""]  # the metric names its block
    row = rows[2]  # IDQN, DQN_Sh(CBR), D²CBRL-DQN
    assert row[1] == "D²CBRL-DQN" and row[2] == "2"
    assert row[3] == f"{mean:.2f} ± {std:.1f}"
    assert row[5] == "96.34 ± 188.1"  # Table I, D²CBRL-DQN, Avg Reward
    text = (out / "table1.md").read_text()
    for published in ("-880.49 ± 284.8", "969.38 ± 248.8 †", "74.34", "283.13 ± 84.9 †"):
        assert published in text
    table2 = (out / "table2.md").read_text()
    assert "-1341.47 ± 241.5" in table2 and "65.05" in table2
    claims = (out / "table1_claims.md").read_text()
    assert "71.7 %" in claims and "-880.6" in claims and "+96.8" in claims and "+73.3 pp" in claims
    assert "71.65 %" in claims  # the same claim recomputed from Table I


def test_claims_are_computed_from_our_means(built: tuple[Path, list[Path]]) -> None:
    out, _ = built
    exp = load_experiment(Path(_results_of(out)) / "exp1-nocoords")
    idqn, d2 = exp.conditions[0], exp.conditions[-1]
    rows = {r["claim"]: r for r in _csv_rows(out / "table2_claims.csv")}
    steps = rows["Avg Steps reduction, D²CBRL-DQN vs. IDQN — ours as steps to convergence"]
    before = np.mean(_summaries(idqn, "average_steps_to_convergence"))
    after = np.mean(_summaries(d2, "average_steps_to_convergence"))
    assert float(steps["ours"]) == pytest.approx(100 * (before - after) / before)
    assert float(steps["paper_text"]) == 60.5
    assert float(steps["paper_derived"]) == pytest.approx(100 * (1346.34 - 529.27) / 1346.34)
    gain = rows["Success rate gain, D²CBRL-DQN − IDQN"]
    expected = 100 * (
        np.mean(_summaries(d2, "success_rate")) - np.mean(_summaries(idqn, "success_rate"))
    )
    assert float(gain["ours"]) == pytest.approx(expected)


def test_fig5_table_puts_125_3_and_41_3_beside_our_stored_cases(
    built: tuple[Path, list[Path]],
) -> None:
    out, _ = built
    exp = load_experiment(Path(_results_of(out)) / "exp2")
    rows = [r for r in _csv_rows(out / "fig5_table.csv") if r["metric"] == "stored_cases"]
    assert len(rows) == 4
    by = {(r["algo"], float(r["delta_zero"])): r for r in rows}
    assert float(by[("d2cbrl", 0.0)]["paper_mean"]) == 125.3
    assert float(by[("d2cbrl", 0.3)]["paper_mean"]) == 41.3
    assert by[("dqn_sh_cbr", 0.0)]["paper_mean"] == ""  # the paper prints none
    for condition in exp.conditions:
        row = by[(condition.algo, condition.value("cbr.delta_zero"))]
        assert float(row["mean"]) == pytest.approx(np.mean(_summaries(condition, "stored_cases")))
    claims = {r["claim"]: r for r in _csv_rows(out / "fig5_claims.csv")}
    reduction = claims["Stored-case reduction, D²CBRL-DQN, δ⁰ = 0 → 0.3"]
    assert float(reduction["paper_text"]) == 3.03
    off = float(by[("d2cbrl", 0.0)]["mean"])
    on = float(by[("d2cbrl", 0.3)]["mean"])
    assert float(reduction["ours"]) == pytest.approx(off / on)
    md = _md_rows(out / "fig5_table.md")
    assert md[0][0] == "Stored Cases (per agent)" and md[2][1] == "D²CBRL-DQN, δ⁰=0"
    assert md[2][-1] == "125.3"
    team = [r for r in md if r[0] == "Stored Cases (team)"]
    assert team and all(r[-1] == "—" for r in team)  # the paper gives no team count


def test_fig6_table_has_one_row_per_n_and_g(built: tuple[Path, list[Path]]) -> None:
    out, _ = built
    exp = load_experiment(Path(_results_of(out)) / "exp3")
    rows = _md_rows(out / "fig6_table.md")
    assert [(int(r[0]), int(r[1])) for r in rows] == [(n, g) for n in EXP3_N for g in EXP3_G]
    for condition in exp.conditions:
        reward = _summaries(condition, "average_reward")
        (row,) = [
            r
            for r in rows
            if (int(r[0]), int(r[1]))
            == (condition.value("env.n_agents"), condition.value("env.grid_size"))
        ]
        cell = row[3] if condition.sharing else row[4]
        assert cell == f"{np.mean(reward):.2f} ± {np.std(reward, ddof=1):.1f}"
    data = _csv_rows(out / "fig6_table.csv")
    assert len(data) == 2 * len(exp.conditions)  # reward and success per condition


def test_iqm_of_five_seeds_trims_the_extremes(tmp_path: Path) -> None:
    for seed in range(5):
        write_run(
            tmp_path / "exp1-coords",
            base_config(algo="d2cbrl", seed=seed, **{"env.global_coords": True}),
        )
    exp = load_experiment(tmp_path / "exp1-coords")
    (condition,) = exp.conditions
    table = page.table(exp, "table1")
    (row,) = [r for r in table.data if r[0] == "average_reward"]
    values = np.array(_summaries(condition, "average_reward"))
    iqm = np.mean(np.sort(values)[1:4])  # int(0.25 · 5) = 1 cut from each end
    assert row[CSV_COLUMNS.index("iqm")] == pytest.approx(iqm)
    low, high = metrics.bootstrap_ci(
        values, metrics.iqm, stats.bootstrap_rng("average_reward", condition.uid)
    )
    assert row[CSV_COLUMNS.index("iqm_ci_low")] == low
    assert row[CSV_COLUMNS.index("iqm_ci_high")] == high
    assert not math.isclose(low, high)


def test_latex_is_a_booktabs_tabular_with_one_line_per_row(built: tuple[Path, list[Path]]) -> None:
    out, _ = built
    for name, n_rows in (
        ("table1", 15),
        ("fig5_table", 16),  # 4 metrics (stored cases per agent and team) × 4 conditions
        ("fig6_table", 4),
        ("table1_claims", 11),  # text claims 5, orderings 4, adaptation 2
    ):
        tex = (out / f"{name}.tex").read_text()
        assert "\\begin{tabular}" in tex and "\\end{tabular}" in tex
        assert "\\toprule" in tex and "\\bottomrule" in tex
        body = tex[tex.index("\\midrule") : tex.index("\\bottomrule")]
        lines = [line for line in body.splitlines() if line.endswith("\\\\")]
        assert len(lines) == n_rows, name
        header = tex[tex.index("\\toprule") : tex.index("\\midrule")]
        columns = re.search(r"\\begin\{tabular\}\{(\w+)\}", tex)
        assert columns is not None
        assert all(
            line.count(" & ") == len(columns.group(1)) - 1
            for line in [*lines, header.splitlines()[1]]
        )
    tex = (out / "table1.tex").read_text()
    assert "DQN\\_Sh(CBR)" in tex and "D$^2$CBRL-DQN" in tex and "$\\pm$" in tex
    assert "Success Rate (\\%)" in tex


def test_latex_escape() -> None:
    assert latex_escape("δ⁰ = 0.3") == "$\\delta^0$ = 0.3"
    assert latex_escape("a_b & 5% #1") == "a\\_b \\& 5\\% \\#1"
    assert latex_escape("-880.49 ± 2.5") == "$-$880.49 $\\pm$ 2.5"
    assert latex_escape("exp1-coords") == "exp1-coords"  # a hyphen stays a hyphen


def test_csv_columns_and_markdown_shape(built: tuple[Path, list[Path]]) -> None:
    out, _ = built
    for name in ("table1", "table2", "fig5_table", "fig6_table"):
        rows = _csv_rows(out / f"{name}.csv")
        assert rows and list(rows[0]) == list(CSV_COLUMNS)
        for row in rows:
            if row["metric"] == "stored_cases_team":  # the 17-column synthetic files: no value
                assert row["mean"] == ""
            else:
                float(row["mean"])  # every cell of ours parses as a number
    for name in ("table1", "fig5_claims", "fig6_table"):
        lines = [
            line for line in (out / f"{name}.md").read_text().splitlines() if line.startswith("|")
        ]
        widths = {
            line.count(" | ")
            for line in lines
            if not line.startswith("|:") and not line.startswith("|-")
        }
        assert len(widths) == 1, name  # every row has as many cells as the header


def test_tables_are_byte_identical_when_built_twice(results_dir: Path, tmp_path: Path) -> None:
    outputs = []
    for attempt in ("a", "b"):
        stats._aggregate.cache_clear()  # recompute every bootstrap
        build_report(results_dir, tmp_path / attempt, figures_too=False)
        outputs.append({p.name: p.read_bytes() for p in sorted((tmp_path / attempt).iterdir())})
    assert outputs[0] == outputs[1]
    assert len(outputs[0]) == 41  # 13 tables (4 of them adaptation) × 3 formats, readme, report


def test_paper_data_matches_the_papers_text() -> None:
    assert paper.TABLE_I["d2cbrl"].avg_steps == paper.PaperValue(274.78, 124.5)
    assert paper.TABLE_II["idqn"].success_rate.mean == 10.71
    assert paper.FIG5_STORED_CASES[("d2cbrl", 0.0)] / paper.FIG5_STORED_CASES[
        ("d2cbrl", 0.3)
    ] == pytest.approx(paper.FIG5_STORED_CASES_REDUCTION, abs=0.005)
    # Table I recomputes to the text's 71.7 % and 73.3 pp (up to the text's rounding).
    i = paper.TABLE_I
    assert 100 * (1 - i["d2cbrl"].avg_steps.mean / i["idqn"].avg_steps.mean) == pytest.approx(
        71.7, abs=0.06
    )
    assert i["d2cbrl"].success_rate.mean - i["idqn"].success_rate.mean == pytest.approx(
        73.3, abs=0.1
    )


def test_a_missing_algorithm_leaves_its_cells_empty(tmp_path: Path) -> None:
    write_run(
        tmp_path / "exp1-coords", base_config(algo="d2cbrl", seed=0, **{"env.global_coords": True})
    )
    exp = load_experiment(tmp_path / "exp1-coords")
    claims = page.table(exp, "table1_claims")
    ours = {row[0]: row[4] for row in claims.data}
    assert ours.pop("Avg Reward of D²CBRL-DQN (“… to”)") is not None
    assert set(ours.values()) == {None}  # no IDQN: nothing to compare with
    assert [row[3] for row in claims.rows].count("—") == len(claims.rows) - 1
    assert {row[-1] for row in claims.data} == {"n/a (< 3 seeds)"}


@pytest.mark.parametrize(
    ("claimed", "low", "high", "n", "null", "expected"),
    [
        (60.5, 40.0, 70.0, 5, 0.0, "yes (paper's value in CI)"),
        (60.5, 10.0, 30.0, 5, 0.0, "direction only"),
        (60.5, -30.0, -10.0, 5, 0.0, "no: the opposite holds"),
        (60.5, -5.0, 30.0, 5, 0.0, "not shown (CI includes no effect)"),
        (-20.0, -30.0, -10.0, 5, 0.0, "yes (paper's value in CI)"),  # a claimed decrease
        (-20.0, -5.0, 30.0, 5, 0.0, "not shown (CI includes no effect)"),
        (-20.0, 5.0, 30.0, 5, 0.0, "no: the opposite holds"),
        (-20.0, -9.0, -1.0, 5, 0.0, "direction only"),
        (3.03, 1.2, 2.0, 5, 1.0, "direction only"),  # a ratio: no effect is 1
        (None, 1.0, 4.0, 3, 0.0, "yes"),  # "adapts faster", no number
        (96.8, 50.0, 150.0, 5, None, "yes (paper's value in CI)"),  # a value claim
        (200.91, 50.0, 150.0, 5, None, "no (paper's value outside CI)"),
        (60.5, 60.0, 61.0, 1, 0.0, "n/a (< 3 seeds)"),
        (60.5, 40.0, 70.0, 2, 0.0, "n/a (< 3 seeds)"),  # two seeds: the CI is their range
    ],
)
def test_claim_verdict(claimed, low, high, n, null, expected) -> None:
    assert verdict(Evidence(n, "seeds", low, high), claimed=claimed, null=null) == expected


@pytest.mark.parametrize(
    ("low", "high", "expected"),
    [
        (-30.0, -10.0, "yes"),
        (10.0, 30.0, "no: the opposite holds"),
        (-5.0, 30.0, "not shown (CI includes no effect)"),
    ],
)
def test_a_claimed_decrease_in_words_holds_below_no_effect(low, high, expected) -> None:
    """ "slightly reduces": no number, the claimed side is below zero."""
    evidence = Evidence(5, "seeds", low, high)
    assert verdict(evidence, claimed=None, null=0.0, direction=-1.0) == expected


def test_fig5_claims_test_the_decay_cost_on_its_claimed_side(tmp_path: Path) -> None:
    """Three seeds where δ⁰ = 0.3 raises D²CBRL-DQN's reward and success and shortens its
    episodes: the paper's "slightly reduces reward and step performance" and "minimal
    performance loss" are then the opposite of what holds."""
    for seed, gain in ((0, 10.0), (1, 30.0), (2, 20.0)):
        for delta_zero in (0.0, 0.3):
            config = base_config(algo="d2cbrl", seed=seed, **{"cbr.delta_zero": delta_zero})
            run = write_run(tmp_path / "exp2", config)
            summary = json.loads((run / "summary.json").read_text())
            summary["average_reward"] = -100.0 + (gain if delta_zero else 0.0)
            summary["success_rate"] = 0.5 + (gain / 100 if delta_zero else 0.0)
            summary["stored_cases"] = 40.0 if delta_zero else 120.0 + seed
            (run / "summary.json").write_text(json.dumps(summary))
    claims = page.table(load_experiment(tmp_path / "exp2"), "fig5_claims")
    holds = {row[0]: row[-1] for row in claims.data}
    ours = {row[0]: row[4] for row in claims.data}
    assert ours["Avg Reward change, D²CBRL-DQN, δ⁰ = 0 → 0.3 < 0"] == pytest.approx(20.0)
    assert holds["Avg Reward change, D²CBRL-DQN, δ⁰ = 0 → 0.3 < 0"] == "no: the opposite holds"
    assert ours["Success rate change, D²CBRL-DQN, δ⁰ = 0 → 0.3 < 0"] == pytest.approx(20.0)
    assert holds["Success rate change, D²CBRL-DQN, δ⁰ = 0 → 0.3 < 0"] == ("no: the opposite holds")
    assert "Avg Steps change (episode length), D²CBRL-DQN, δ⁰ = 0 → 0.3 > 0" in holds
    assert ours["Stored-case reduction, D²CBRL-DQN, δ⁰ = 0 → 0.3"] == pytest.approx(121 / 40)
    assert holds["Stored-case reduction, D²CBRL-DQN, δ⁰ = 0 → 0.3"] == (
        "yes (paper's value in CI)"  # 3.03× lies in [120, 122] / 40
    )


def test_claims_carry_paired_cis_over_common_seeds(tmp_path: Path) -> None:
    """Three seeds where D²CBRL-DQN beats IDQN by 10, 30 and 20 points: the paired CI of the
    gain lies within [10, 30] and excludes 0, so the gain holds; an unpaired seed is left out."""
    for seed, (idqn, d2) in enumerate(((0.2, 0.3), (0.4, 0.7), (0.3, 0.5), (0.5, None))):
        for algo, success in (("idqn", idqn), ("d2cbrl", d2)):
            if success is not None:
                run_dir = write_run(tmp_path / "exp1-nocoords", base_config(algo=algo, seed=seed))
                summary = json.loads((run_dir / "summary.json").read_text())
                summary["success_rate"] = success  # the value the tables read
                (run_dir / "summary.json").write_text(json.dumps(summary))
    claims = page.table(load_experiment(tmp_path / "exp1-nocoords"), "table2_claims")
    row = next(r for r in claims.data if r[0] == "Success rate gain, D²CBRL-DQN − IDQN")
    ci_low, ci_high, n_seeds, holds = row[5:]
    assert n_seeds == 3 and 10.0 - 1e-9 <= ci_low <= ci_high <= 30.0 + 1e-9 and ci_low > 0
    assert holds == "direction only"  # 54.3 pp lies outside [10, 30]


def test_team_stored_cases_are_dashes_for_runs_written_before_the_column(
    built: tuple[Path, list[Path]],
) -> None:
    """The synthetic runs are written in the 17-column schema: no team count is invented."""
    out, _ = built
    rows = [r for r in _csv_rows(out / "fig5_table.csv") if r["metric"] == "stored_cases_team"]
    assert (
        len(rows) == 4
        and {r["mean"] for r in rows} == {""}
        and {r["n_seeds"] for r in rows} == {"0"}
    )


def test_team_stored_cases_are_the_mean_of_the_team_column(tmp_path: Path) -> None:
    for seed in (0, 1):
        write_run(tmp_path / "exp2", base_config(algo="d2cbrl", seed=seed), team=True)
    exp = load_experiment(tmp_path / "exp2")
    table = page.table(exp, "fig5_table")
    assert table is not None
    (row,) = [r for r in table.data if r[0] == "stored_cases_team"]
    (condition,) = exp.conditions
    team = [np.mean(run.table["team_case_base_size"]) for run in condition.runs]
    per_agent = _summaries(condition, "stored_cases")
    assert row[CSV_COLUMNS.index("mean")] == pytest.approx(np.mean(team))
    assert np.mean(team) == pytest.approx(2 * np.mean(per_agent))  # two agents' own bases


def test_renderers_escape_and_align() -> None:
    table = Table(
        name="t",
        title="T",
        header=("a|b", "n"),
        align="lr",
        rows=(("x", "1"), ("y|z", "22")),
        data_header=("a", "flag", "v"),
        data=(("x", True, 0.1), ("y", None, 1e-300)),
        group_starts=(0, 1),
    )
    md = render_markdown(table, title=False)
    assert md.splitlines()[1].startswith("|:") and md.splitlines()[1].endswith(":|")
    assert "y\\|z" in md and "a\\|b" in md
    assert render_csv(table) == "a,flag,v\nx,true,0.1\ny,,1e-300\n"
    tex = render_latex(table).splitlines()
    assert tex[tex.index("x & 1 \\\\") + 1] == "\\midrule"  # a rule between the two blocks


def test_a_claim_is_computed_over_the_seeds_both_settings_hold(tmp_path: Path) -> None:
    """δ⁰ = 0 has seeds 0–2, δ⁰ = 0.3 only 0–1: the claim (and its CI) use seeds 0–1, so a
    third seed of one side alone cannot put our number outside its own CI."""
    for seed, cases in ((0, 120.0), (1, 80.0), (2, 400.0)):
        for delta_zero in (0.0, 0.3):
            if seed == 2 and delta_zero:
                continue
            config = base_config(algo="d2cbrl", seed=seed, **{"cbr.delta_zero": delta_zero})
            run = write_run(tmp_path / "exp2", config)
            summary = json.loads((run / "summary.json").read_text())
            summary["stored_cases"] = 40.0 if delta_zero else cases
            (run / "summary.json").write_text(json.dumps(summary))
    claims = page.table(load_experiment(tmp_path / "exp2"), "fig5_claims")
    (row,) = [r for r in claims.data if r[0] == "Stored-case reduction, D²CBRL-DQN, δ⁰ = 0 → 0.3"]
    assert row[4] == pytest.approx(100 / 40)  # (120 + 80) / 2 over 40, not (120 + 80 + 400) / 3
    assert row[5] <= row[4] <= row[6] and row[7] == 2
