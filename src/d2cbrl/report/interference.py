"""The interference table every experiment with case learners gets (beyond the paper): how often
the other agents' outcomes move the trust of the cases an agent reused in Revise, and whether
that goes with failure (:mod:`d2cbrl.metrics.interference`, docs/design.md#interference)."""

from __future__ import annotations

import math

import numpy as np

from d2cbrl import metrics
from d2cbrl.config import CASE_LEARNERS
from d2cbrl.report.cells import DASH, num
from d2cbrl.report.conditions import ExperimentResults
from d2cbrl.report.table import Cell, Table

__all__ = ["interference_table"]

# (column header, InterferenceSummary field, scale, digits): mean ± sample std over seeds.
_MEASURES: tuple[tuple[str, str, float, int], ...] = (
    ("Reused a case (%)", "reused", 100.0, 1),
    ("With interference (%)", "interfered", 100.0, 1),
    ("Opposed cases", "opposed", 1.0, 2),
    ("Decayed in use", "decayed", 1.0, 2),
    ("Trust removed", "trust_removed", 1.0, 3),
)
# (column header, field with, field without): success (%) with / without interference.
_PAIRS: tuple[tuple[str, str, str], ...] = (
    ("Success with / without (%)", "success_with", "success_without"),
    (
        "After a success: next-episode success with / without (%)",
        "next_success_with",
        "next_success_without",
    ),
)
RHO_HEADER = "ρ(interference, failure) over layouts"


def _mean_of(values: list[float | None]) -> float | None:
    known = [v for v in values if v is not None]
    return float(np.mean(known)) if known else None


def _pct(value: float | None) -> str:
    return DASH if value is None else num(100.0 * value, 1)


def _rho_text(trend: metrics.Trend | None) -> str:
    if trend is None or math.isnan(trend.rho):
        return DASH
    return f"{num(trend.rho, 2)} (n = {trend.n}, p = {num(trend.p_increasing, 3)})"


def interference_table(experiment: ExperimentResults, name: str, title: str) -> Table:
    """Per condition with a case memory whose runs have the interference columns: the share of
    agent-episodes that reused a case and that had interference, the mean counts and trust
    removed per agent-episode (mean ± sample std over seeds of the per-run values); the success
    of agent-episodes that reused a case with and without interference, in that episode and —
    for those that succeeded — in the agent's next one on the same layout (means over seeds);
    and Spearman's ρ across the (seed, layout) points between the layout's share of
    agent-episodes with interference and its failure rate, with the one-sided p of ρ > 0. Runs
    written before the columns existed are left out, and so is a condition without such runs."""
    rows: list[tuple[str, ...]] = []
    data: list[tuple[Cell, ...]] = []
    for condition in experiment.conditions:
        if condition.algo not in CASE_LEARNERS:
            continue
        runs = [run for run in condition.runs if run.table.has("trust_interference")]
        if not runs:
            continue
        summaries = [metrics.interference_summary(run.table) for run in runs]
        cells: list[str] = []
        for _, field, scale, digits in _MEASURES:
            values = np.array([scale * getattr(s, field) for s in summaries])
            mean, std = metrics.mean_std(values)
            cells.append(
                f"{num(mean, digits)} ± {num(std, digits)}"
                if values.size > 1
                else num(mean, digits)
            )
            data.append((condition.label, field, len(runs), mean, std))
        for _, with_field, without_field in _PAIRS:
            pair = [
                _mean_of([getattr(s, f) for s in summaries]) for f in (with_field, without_field)
            ]
            cells.append(f"{_pct(pair[0])} / {_pct(pair[1])}")
            for field, value in zip((with_field, without_field), pair, strict=True):
                data.append((condition.label, field, len(runs), value, None))
        by_layout = [metrics.interference_by_layout(run.table) for run in runs]
        x = np.concatenate([share for share, _ in by_layout])
        y = np.concatenate([failure for _, failure in by_layout])
        trend = metrics.rank_trend(x, y) if x.size >= 3 else None
        cells.append(_rho_text(trend))
        rho = None if trend is None or math.isnan(trend.rho) else trend.rho
        data.append((condition.label, "rho_layout", len(runs), rho, None))
        rows.append((condition.label, str(len(runs)), *cells))
    return Table(
        name=name,
        title=title,
        header=(
            "Condition",
            "Seeds",
            *(header for header, *_ in _MEASURES),
            *(header for header, *_ in _PAIRS),
            RHO_HEADER,
        ),
        align="lr" + "r" * (len(_MEASURES) + len(_PAIRS) + 1),
        rows=tuple(rows),
        data_header=("condition", "measure", "seeds", "mean", "std"),
        data=tuple(data),
        notes=(
            "Per agent-episode: the cases it reused whose trust another agent's outcome moved the "
            "opposite way in the same Revise (opposed), that another agent's success decayed by "
            "δ⁰ (decayed in use), and the trust the other agents' Revise steps removed from them "
            "(docs/design.md#interference). An agent-episode has interference when any of the "
            "three is positive. D²CBRL-DQN revises each base with its owner's outcome only: its "
            "counts are of copies of the problem in other agents' bases (what one shared base "
            "would have interfered on), and no trust is removed. Success with / without: of the "
            "agent-episodes that reused a case, in that episode (partly by definition: an "
            "opposed case needs an agent that failed, a decayed one an agent that succeeded); "
            "after a success: of those that also succeeded, the agent's next episode on the "
            "same layout; means over seeds. ρ: Spearman's rank correlation over every (seed, "
            "layout) between the layout's share of agent-episodes with interference and its "
            "failure rate, p one-sided for ρ > 0. Not in the paper; learners without cases are "
            "not shown.",
        ),
    )
