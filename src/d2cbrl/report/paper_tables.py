"""Tables of the paper's figures beyond the long-table layout: Fig. 6 per (N, G) cell, and
Fig. 5's δ⁰ levels beside the other experiments' runs of the same setting."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence

import numpy as np

from d2cbrl import metrics
from d2cbrl.catalog.page import MIN_FOR_VERDICT, DecayLevelsTable, Fig6Table
from d2cbrl.catalog.paper_experiments import PAPER_EXPERIMENTS
from d2cbrl.config import CASE_LEARNERS
from d2cbrl.report.cells import CSV_COLUMNS, DASH, data_row, mean_std_text, num, seed_count
from d2cbrl.report.conditions import (
    Condition,
    ExperimentResults,
    algo_label,
    paired,
    paper_order,
)
from d2cbrl.report.measures import METRICS
from d2cbrl.report.metric_tables import metrics_table
from d2cbrl.report.stats import BOOTSTRAP_RESAMPLES, aggregate, bootstrap_rng
from d2cbrl.report.table import Cell, Table

__all__ = ["decay_levels_table", "fig6_table", "sharing_gain_text"]


def _without_delta_zero(condition: Condition) -> str:
    data = json.loads(condition.uid)
    del data["cbr"]["delta_zero"]
    return json.dumps(data, sort_keys=True)


def _paper_first(name: str) -> tuple[bool, str]:
    """Sort key of experiment names: the paper's experiments, then the studies beyond it."""
    return name not in PAPER_EXPERIMENTS, name


def _levels(
    experiment: ExperimentResults, others: Sequence[ExperimentResults]
) -> list[tuple[Condition, list[str]]]:
    """``experiment``'s conditions and the case learners' conditions of ``others`` in its
    settings but for δ⁰, each with the names of the experiments that hold its runs: one entry
    per distinct set of runs, less those of ``others`` whose runs another entry holds in full
    (a study holding some seeds of Experiment 1's runs adds no row)."""
    settings = {_without_delta_zero(c) for c in experiment.conditions}
    held: dict[tuple[str, frozenset[str]], tuple[Condition, list[str]]] = {}
    for source in (experiment, *(o for o in others if o.name != experiment.name)):
        for c in source.conditions:
            if source is experiment or (
                c.algo in CASE_LEARNERS and _without_delta_zero(c) in settings
            ):
                key = (c.uid, frozenset(run.run_id for run in c.runs))
                held.setdefault(key, (c, []))[1].append(source.name)
    return [
        (c, sorted(names, key=_paper_first))
        for (uid, runs), (c, names) in held.items()
        if experiment.name in names or not any(u == uid and runs < more for u, more in held)
    ]


def decay_levels_table(
    entry: DecayLevelsTable, experiment: ExperimentResults, others: Sequence[ExperimentResults]
) -> Table | None:
    """Experiment 2's δ⁰ levels beside those of the same setting in ``others``: a condition of
    another experiment joins when its config differs from one of ``experiment``'s only in
    ``cbr.delta_zero`` (Experiment 1 without coordinates runs exp2's setting at the default
    δ⁰ = 0.1, with the same seeds and so the same layouts). A condition that several
    experiments hold with the same runs (a study that copies Experiment 1's runs) is one row
    naming them all (:func:`_levels`). Rows per learner in δ⁰ order; None when no other
    experiment holds such a condition (the table would repeat Fig. 5's)."""
    levels = _levels(experiment, others)
    if len(levels) == len(experiment.conditions):
        return None
    levels.sort(key=lambda item: (paper_order(item[0].config), item[1]))
    conditions = [
        dataclasses.replace(
            c,
            label=f"{algo_label(c.algo, c.sharing)}, δ⁰={c.value('cbr.delta_zero'):g} "
            f"({', '.join(names)})",
        )
        for c, names in levels
    ]
    return metrics_table(entry.name, entry.title, conditions, entry.metrics, notes=entry.notes)


def _sharing_cells(experiment: ExperimentResults) -> dict[tuple[int, int, bool], Condition]:
    """Fig. 6's cells: D²CBRL-DQN's conditions by (N, G, sharing), the first of any two."""
    cells: dict[tuple[int, int, bool], Condition] = {}
    for c in experiment.conditions:
        if c.algo == "d2cbrl":
            cells.setdefault((c.value("env.n_agents"), c.value("env.grid_size"), c.sharing), c)
    return cells


def sharing_gain_text(on: Condition | None, off: Condition | None, metric: str, digits: int) -> str:
    """One cell's gain from sharing: the mean over the seeds both conditions hold of sharing −
    no sharing (they meet the same layouts), with its paired percentile-bootstrap 95 % CI from
    :data:`~d2cbrl.catalog.page.MIN_FOR_VERDICT` seeds on; with fewer, the gain alone and the
    number of seeds; a dash when no seed is paired."""
    seeds, x, y = paired(off, on, metric)
    if not seeds:
        return DASH
    gain = float(np.mean(y - x))

    def signed(value: float) -> str:
        return ("+" if value > 0 else "") + num(value, digits)

    if len(seeds) < MIN_FOR_VERDICT:
        return f"{signed(gain)} ({len(seeds)} seed{'s' if len(seeds) > 1 else ''})"
    assert on is not None
    rng = bootstrap_rng(f"fig6-cell:{metric}", on.uid)
    low, high = metrics.paired_bootstrap_ci(
        x,
        y,
        lambda a, b, axis=-1: np.mean(b - a, axis=axis),
        rng,
        BOOTSTRAP_RESAMPLES,
        vectorized=True,
    )
    return f"{signed(gain)} [{signed(low)}, {signed(high)}]"


def fig6_table(entry: Fig6Table, experiment: ExperimentResults) -> Table:
    """Fig. 6 as numbers: reward and success rate (mean ± std over seeds) per N × G, with and
    without case sharing (D²CBRL-DQN runs only), and each cell's gain from sharing with its
    paired CI (:func:`sharing_gain_text`). The paper prints no numbers for Fig. 6."""
    cells = _sharing_cells(experiment)
    reward, success = METRICS["average_reward"], METRICS["success_rate"]
    rows: list[tuple[str, ...]] = []
    data: list[tuple[Cell, ...]] = []
    wins = {"average_reward": [0, 0], "success_rate": [0, 0]}  # [gain positive, paired cells]
    for n, g in sorted({(n, g) for n, g, _ in cells}):
        on, off = cells.get((n, g, True)), cells.get((n, g, False))
        aggs = {
            (m.id, sharing): (None if c is None else aggregate(c, m.id))
            for m in (reward, success)
            for sharing, c in ((True, on), (False, off))
        }
        for m in (reward, success):
            both, x, y = paired(off, on, m.id)
            if both:  # the cell's paired gain, as the claims' sign test counts it
                wins[m.id][0] += float(np.mean(y - x)) > 0
                wins[m.id][1] += 1
        seeds = " / ".join(seed_count([aggs[("average_reward", s)]]) for s in (True, False))
        rows.append(
            (
                str(n),
                str(g),
                seeds,
                *(
                    mean_std_text(aggs[(m.id, s)], m.digits)
                    for m in (reward, success)
                    for s in (True, False)
                ),
                *(sharing_gain_text(on, off, m.id, m.digits) for m in (reward, success)),
            )
        )
        for m in (reward, success):
            for cell in (on, off):
                if cell is not None:
                    data.append(data_row(cell, m.id, aggs[(m.id, cell.sharing)]))
    ignored = sum(c.algo != "d2cbrl" for c in experiment.conditions)
    notes = [
        "Ours: mean ± sample std over seeds (as the paper's Fig. 6; one seed: its value); IQM "
        "and 95 % CIs in the CSV. The paper prints no numbers for Fig. 6.",
        "Gain: sharing − no sharing, the mean over the seeds both hold (they meet the same "
        f"layouts), with its paired percentile-bootstrap 95 % CI from {MIN_FOR_VERDICT} seeds "
        "on (fewer: the gain alone, and its number of seeds).",
        "Gain positive: "
        f"reward in {wins['average_reward'][0]}/{wins['average_reward'][1]} (N, G) cells, "
        f"success rate in {wins['success_rate'][0]}/{wins['success_rate'][1]} "
        "(the paper: “consistent performance gains in both metrics”).",
    ]
    if ignored:
        notes.append(f"{ignored} condition(s) of other algorithms in this folder are left out.")
    return Table(
        name=entry.name,
        title=entry.title,
        header=(
            "N",
            "G",
            "Seeds (with / without)",
            "Avg Reward, sharing",
            "Avg Reward, no sharing",
            "Success (%), sharing",
            "Success (%), no sharing",
            "Reward gain [95 % CI]",
            "Success gain (pp) [95 % CI]",
        ),
        align="rrrllllll",
        rows=tuple(rows),
        data_header=CSV_COLUMNS,
        data=tuple(data),
        notes=tuple(notes),
    )
