"""Fig. 6's claims across the (N, G) cells: per-cell gains paired by seed, the mean gain's CI,
the sign test and the rank trends, on runs whose summaries are set by hand."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from scipy import stats

from d2cbrl.report import build_report, page, readme
from d2cbrl.report.conditions import load_experiment
from d2cbrl.report.table import Table
from report.synthetic_results import base_config, exp3_config, write_run

N_VALUES, G_VALUES = (2, 4, 6), (10, 15, 20)


def _success(n: int, g: int, sharing: bool, seed: int) -> float:
    # sharing gains N + G / 10 points, seed 1 a point more than seed 0: growing with N, and
    # with G only a little (the per-cell gain ranks by N first)
    return 0.40 + (0.01 * (n + g / 10) + 0.01 * seed if sharing else 0.0)


def _reward(n: int, g: int, sharing: bool, seed: int) -> float:
    return -100.0 - (10.0 * n if sharing else 0.0) + seed  # sharing costs reward, more with N


def _write_exp3(folder: Path, seeds: tuple[int, ...] = (0, 1)) -> None:
    for n in N_VALUES:
        for g in G_VALUES:
            for sharing in (True, False):
                for seed in seeds:
                    run = write_run(folder, exp3_config(n, g, sharing, seed))
                    summary = json.loads((run / "summary.json").read_text())
                    summary["success_rate"] = _success(n, g, sharing, seed)
                    summary["average_reward"] = _reward(n, g, sharing, seed)
                    (run / "summary.json").write_text(json.dumps(summary))


def _rows(table: Table | None) -> dict[str, tuple[str, ...]]:
    return {str(row[0]): tuple(str(cell) for cell in row) for row in table.rows}


def test_gains_are_paired_by_seed_and_tested_across_cells(tmp_path: Path) -> None:
    _write_exp3(tmp_path / "exp3")
    table = page.table(load_experiment(tmp_path / "exp3"), "fig6_claims")
    rows = _rows(table)
    gains = [n + g / 10 + 0.5 for n in N_VALUES for g in G_VALUES]  # pp; seeds 0 and 1 averaged
    mean = sum(gains) / len(gains)  # 4 + 1.5 + 0.5 = 6 points
    assert rows["Success rate gain from sharing, mean over (N, G) cells"][2] == f"+{mean:.2f} pp"
    assert rows["Success rate gain from sharing, mean over (N, G) cells"][4] == "yes"
    assert "(9 cells)" in rows["Success rate gain from sharing, mean over (N, G) cells"][3]
    better = rows["Success rate: cells where sharing is better"]
    assert better[2] == "9 of 9" and better[3] == f"sign test p = {1 / 512:.3g}"
    assert better[4] == "yes"
    by_n = stats.spearmanr([n for n in N_VALUES for _ in G_VALUES], gains, alternative="greater")
    assert rows["Success rate gain grows with N"][2] == f"ρ = {by_n.statistic:+.2f}"
    assert rows["Success rate gain grows with N"][4] == "yes"
    by_g = stats.spearmanr([g for _ in N_VALUES for g in G_VALUES], gains, alternative="greater")
    assert by_g.pvalue > 0.05  # G's share of the gain is small beside N's
    assert rows["Success rate gain grows with G"][4] == "not shown (p ≥ 0.05)"
    # reward: sharing costs 10 N (seed terms cancel in the pair) — the opposite of the claims
    assert rows["Avg Reward gain from sharing, mean over (N, G) cells"][2] == "-40.00"
    assert rows["Avg Reward gain from sharing, mean over (N, G) cells"][4] == (
        "no: the opposite holds"
    )
    assert rows["Avg Reward: cells where sharing is better"][2] == "0 of 9"
    assert rows["Avg Reward: cells where sharing is better"][4] == "no: the opposite holds"
    assert rows["Avg Reward gain grows with N"][4] == "no: the opposite holds"
    flat_in_g = rows["Avg Reward gain grows with G"]  # the same cost at every G: ρ = 0
    assert flat_in_g[2:] == ("ρ = +0.00", "Spearman p = 0.5", "not shown (p ≥ 0.05)")
    assert len(table.data) == len(table.rows) and len(table.data_header) == len(table.data[0])


def test_one_seed_per_cell_is_enough_and_too_few_values_give_no_verdict(tmp_path: Path) -> None:
    """The committed minimum at the paper's sizes is one seed per cell: the cells, not the seeds,
    are the sample. With two values of G (here: one) a trend gets no verdict."""
    for n in N_VALUES:
        for sharing in (True, False):
            config = base_config(
                algo="d2cbrl", sharing=sharing, seed=0, **{"env.n_agents": n, "env.grid_size": 10}
            )
            write_run(tmp_path / "exp3", config)
    rows = _rows(page.table(load_experiment(tmp_path / "exp3"), "fig6_claims"))
    assert rows["Success rate gain grows with G"][4] == "n/a (< 3 values of G)"
    assert not rows["Success rate gain grows with N"][4].startswith("n/a")
    assert "(3 cells)" in rows["Success rate gain from sharing, mean over (N, G) cells"][3]


def test_two_cells_give_no_verdict(tmp_path: Path) -> None:
    for n in (2, 4):
        for sharing in (True, False):
            config = base_config(algo="d2cbrl", sharing=sharing, seed=0, **{"env.n_agents": n})
            write_run(tmp_path / "exp3", config)
    rows = _rows(page.table(load_experiment(tmp_path / "exp3"), "fig6_claims"))
    assert {row[4] for row in rows.values()} == {"n/a (< 3 cells)"}


def test_the_report_and_readme_blocks_carry_fig6_claims(tmp_path: Path) -> None:
    _write_exp3(tmp_path / "results" / "exp3", seeds=(0,))
    build_report(tmp_path / "results", tmp_path / "out", figures_too=False)
    assert (tmp_path / "out" / "fig6_claims.md").exists()
    assert "fig6_claims" in (tmp_path / "out" / "report.md").read_text(encoding="utf-8")
    found = readme.blocks_in((tmp_path / "out" / "readme_tables.md").read_text("utf-8"))
    assert {"fig6", "fig6-claims"} <= set(found)  # no sweep.json: no profile suffix
    assert found["fig6-claims"].startswith("| Claim")


@pytest.mark.parametrize("sharing", [True, False])
def test_cells_missing_one_side_are_left_out(tmp_path: Path, sharing: bool) -> None:
    _write_exp3(tmp_path / "exp3", seeds=(0,))
    extra = base_config(algo="d2cbrl", sharing=sharing, seed=0, **{"env.n_agents": 8})
    write_run(tmp_path / "exp3", extra)  # N = 8 on one side only: not a cell
    rows = _rows(page.table(load_experiment(tmp_path / "exp3"), "fig6_claims"))
    assert rows["Success rate: cells where sharing is better"][2] == "9 of 9"


@pytest.mark.parametrize("seeds", [(0,), (0, 1)])
def test_one_seed_per_cell_shows_its_value_without_a_spread(
    tmp_path: Path, seeds: tuple[int, ...]
) -> None:
    """One seed has no spread: Fig. 6's table and heatmaps show the value alone, not "± 0.0";
    two seeds show mean ± sample std."""
    from d2cbrl.report import paper_figures

    _write_exp3(tmp_path / "exp3", seeds)
    experiment = load_experiment(tmp_path / "exp3")
    row = next(r for r in page.table(experiment, "fig6_table").rows if r[:2] == ("2", "10"))
    # N = 2, G = 10, sharing: reward −120 (+ seed), success 40 + 2 + 1 (+ seed) %
    if seeds == (0,):
        assert row[2:] == (
            "1 / 1", "-120.00", "-100.00", "43.00", "40.00", "-20.00 (1 seed)", "+3.00 (1 seed)"
        )  # fmt: skip
    else:
        assert row[2:] == (
            "2 / 2", "-119.50 ± 0.7", "-99.50 ± 0.7", "43.50 ± 0.7", "40.00 ± 0.0",
            "-20.00 (2 seeds)", "+3.50 (2 seeds)",
        )  # fmt: skip
    fig = paper_figures.heatmap_figure(experiment, "average_reward", "Fig. 6a")
    texts = [t.get_text() for ax in fig.axes[:2] for t in ax.texts]
    assert len(texts) == 2 * len(N_VALUES) * len(G_VALUES)
    assert ("-120.0" if seeds == (0,) else "-119.5\n± 0.7") in texts
    assert all(("±" in t) == (len(seeds) > 1) for t in texts)
    note = fig.get_supxlabel()
    assert ("one seed's value" in note) == (seeds == (0,))


def test_from_three_seeds_each_cell_gets_its_paired_gain_with_a_ci(tmp_path: Path) -> None:
    """Cell (N = 2, G = 10): sharing gains 3, 4, 5 points on seeds 0, 1, 2 (mean 4, a paired
    percentile-bootstrap CI within [3, 5] that is not a point) and costs exactly 20 reward on
    every seed (a CI of one point)."""
    _write_exp3(tmp_path / "exp3", (0, 1, 2))
    experiment = load_experiment(tmp_path / "exp3")
    row = next(r for r in page.table(experiment, "fig6_table").rows if r[:2] == ("2", "10"))
    assert row[2] == "3 / 3"
    assert row[7] == "-20.00 [-20.00, -20.00]"
    gain, ci = row[8].split(" [")
    low, high = (float(v) for v in ci.rstrip("]").split(", "))
    assert gain == "+4.00" and 3.0 <= low < 4.0 < high <= 5.0
    assert ci.startswith("+"), "a positive bound is signed, as the gain is"
    from d2cbrl.report.paper_tables import sharing_gain_text

    some = experiment.conditions[0]
    assert sharing_gain_text(None, some, "success_rate", 2) == "—"  # no seed paired


def test_the_table_counts_cells_by_paired_gain_not_by_unpaired_means(tmp_path: Path) -> None:
    """Sharing's seed 1 is poor and has no seed 1 without sharing to pair with: its mean over
    both seeds is below no sharing's, but on the seed both hold sharing is better — the cell
    counts as a gain, as the claims' sign test counts it."""
    values = {(True, 0): (0.50, -90.0), (True, 1): (0.20, -200.0), (False, 0): (0.45, -95.0)}
    for (sharing, seed), (success, reward) in values.items():
        config = base_config(
            algo="d2cbrl", sharing=sharing, seed=seed, **{"env.n_agents": 2, "env.grid_size": 10}
        )
        run = write_run(tmp_path / "exp3", config)
        summary = json.loads((run / "summary.json").read_text())
        summary["success_rate"], summary["average_reward"] = success, reward
        (run / "summary.json").write_text(json.dumps(summary))
    table = page.table(load_experiment(tmp_path / "exp3"), "fig6_table")
    assert table is not None
    (row,) = table.rows
    assert row[-2:] == ("+5.00 (1 seed)", "+5.00 (1 seed)")  # reward, then success (pp)
    (note,) = [n for n in table.notes if n.startswith("Gain positive")]
    assert "reward in 1/1 (N, G) cells, success rate in 1/1" in note
