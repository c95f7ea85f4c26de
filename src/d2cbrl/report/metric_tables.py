"""The report's one long-table layout: rows grouped by metric, one per condition.

Each row: the condition, its seeds, mean ± std and IQM [95 % CI] over seeds, and — where the
page declares the paper's numbers (:class:`~d2cbrl.catalog.page.PaperCell`) — the paper's.
Table I / II, Fig. 5's table, every study's summary and the exp-comm / exp-memory tables are
this layout (:func:`metrics_table`), declared as a
:class:`~d2cbrl.catalog.page.MetricsTable`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from d2cbrl.catalog.page import PaperCell, PaperValue
from d2cbrl.report.cells import (
    CSV_COLUMNS,
    data_row,
    iqm_ci_text,
    mean_std_text,
    paper_text,
)
from d2cbrl.report.conditions import Condition, matches
from d2cbrl.report.measures import METRICS
from d2cbrl.report.stats import BOOTSTRAP_RESAMPLES, aggregate
from d2cbrl.report.table import Cell, Table

__all__ = ["STATS_NOTE", "metrics_table", "paper_lookup", "unconverged_note"]

STATS_NOTE = (
    "Ours: mean ± sample std over seeds; IQM = interquartile mean with a 95 % "
    f"percentile-bootstrap CI ({BOOTSTRAP_RESAMPLES} resamples). Seeds: finished runs with a value."
)

PaperLookup = Callable[[Condition, str], tuple[PaperValue | None, str]]


def paper_lookup(cells: Sequence[PaperCell]) -> PaperLookup:
    """(condition, metric) → (the paper's value, its mark) of the first of ``cells`` that
    matches, else (None, "")."""

    def lookup(condition: Condition, metric_id: str) -> tuple[PaperValue | None, str]:
        for cell in cells:
            if cell.metric == metric_id and matches(condition, cell.match):
                return cell.value, cell.mark
        return None, ""

    return lookup


def metrics_table(
    name: str,
    title: str,
    conditions: Sequence[Condition],
    metric_ids: Sequence[str],
    *,
    first_column: str = "Condition",
    paper_values: PaperLookup | None = None,
    notes: Sequence[str] = (),
) -> Table:
    """Rows grouped by metric, one per condition: mean ± std, IQM [CI], and the paper's value
    (a "Paper" column only with ``paper_values``); :data:`STATS_NOTE`, then ``notes``."""
    header = ["Metric", first_column, "Seeds", "Ours: mean ± std", "Ours: IQM [95% CI]"]
    if paper_values is not None:
        header.append("Paper")
    rows: list[tuple[str, ...]] = []
    data: list[tuple[Cell, ...]] = []
    starts: list[int] = []
    for metric_id in metric_ids:
        metric = METRICS[metric_id]
        starts.append(len(rows))
        for i, condition in enumerate(conditions):
            agg = aggregate(condition, metric_id)
            value, mark = (None, "") if paper_values is None else paper_values(condition, metric_id)
            row = [
                metric.label if i == 0 else "",
                condition.label,
                str(0 if agg is None else agg.n),
                mean_std_text(agg, metric.digits),
                iqm_ci_text(agg, metric.digits),
            ]
            if paper_values is not None:
                row.append(paper_text(value, mark))
            rows.append(tuple(row))
            data.append(data_row(condition, metric_id, agg, value))
    return Table(
        name=name,
        title=title,
        header=tuple(header),
        align="llr" + "l" * (len(header) - 3),
        rows=tuple(rows),
        data_header=CSV_COLUMNS,
        data=tuple(data),
        notes=(STATS_NOTE, *notes),
        group_starts=tuple(starts),
    )


def unconverged_note(conditions: Sequence[Condition]) -> str:
    """How many (agent, layout) pairs never converged, per condition over all its seeds."""
    parts = []
    for condition in conditions:
        done = [r for r in condition.runs if r.value("unconverged_layouts") is not None]
        if not done:
            continue
        unconverged = sum(int(r.value("unconverged_layouts") or 0) for r in done)
        pairs = sum(
            r.config.env.n_agents * math.ceil(r.config.episodes / r.config.env.shift_every)
            for r in done
        )
        parts.append(f"{condition.label} {unconverged}/{pairs}")
    return (
        "Steps to convergence: (agent, layout) pairs that never converged (counted with all "
        "their steps), over all seeds: " + "; ".join(parts) + "."
    )
