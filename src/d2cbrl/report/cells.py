"""How one cell of the report's tables reads, and the CSV row behind it.

Every cell aggregates one metric over the seeds of one condition (:func:`.stats.aggregate`):
mean ± sample std (:func:`mean_std_text`), IQM [95 % CI] (:func:`iqm_ci_text`), the paper's
value (:func:`paper_text`); the CSV keeps the numbers (:data:`CSV_COLUMNS`, :func:`data_row`).
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from d2cbrl import metrics
from d2cbrl.catalog.page import PaperValue
from d2cbrl.report.conditions import Condition
from d2cbrl.report.measures import METRICS
from d2cbrl.report.table import Cell

__all__ = [
    "CSV_COLUMNS",
    "DASH",
    "data_row",
    "iqm_ci_text",
    "mean_std_text",
    "num",
    "paper_text",
    "seed_count",
]

DASH = "—"  # no value


def num(value: float, digits: int) -> str:
    """``value`` with ``digits`` decimals, never ``-0.00``."""
    text = f"{value:.{digits}f}"
    return text[1:] if re.fullmatch(r"-0\.?0*", text) else text


def mean_std_text(agg: metrics.SeedAggregate | None, digits: int) -> str:
    """Mean ± sample std, or the value alone from one seed (no spread; the tables that use it
    have a seeds column)."""
    if agg is None:
        return DASH
    if agg.n == 1:
        return num(agg.mean, digits)
    return f"{num(agg.mean, digits)} ± {num(agg.std, max(digits - 1, 1))}"


def iqm_ci_text(agg: metrics.SeedAggregate | None, digits: int) -> str:
    """IQM [95 % CI low, high]."""
    if agg is None:
        return DASH
    low, high = num(agg.iqm_ci_low, digits), num(agg.iqm_ci_high, digits)
    return f"{num(agg.iqm, digits)} [{low}, {high}]"


def paper_text(value: PaperValue | None, mark: str = "") -> str:
    """The paper's number as it prints it (``:g``), ± its std where it prints one."""
    if value is None:
        return DASH
    if value.std is None:
        return f"{value.mean:g}{mark}"
    return f"{value.mean:g} ± {value.std:g}{mark}"


def seed_count(aggs: Sequence[metrics.SeedAggregate | None]) -> str:
    """The seeds behind some cells: ``5``, or ``4/5`` where the metrics have different counts."""
    counts = sorted({a.n for a in aggs if a is not None})
    return "/".join(map(str, counts)) if counts else "0"


#: The CSV columns shared by every per-condition metric table (one row per condition × metric).
CSV_COLUMNS: tuple[str, ...] = (
    "metric",
    "unit",
    "condition",
    "algo",
    "sharing",
    "global_coords",
    "n_agents",
    "grid_size",
    "delta_zero",
    "n_seeds",
    "seeds",
    "mean",
    "std",
    "iqm",
    "iqm_ci_low",
    "iqm_ci_high",
    "paper_mean",
    "paper_std",
)
# The config fields of CSV_COLUMNS, after the learner and its sharing.
_CSV_FIELDS = ("env.global_coords", "env.n_agents", "env.grid_size", "cbr.delta_zero")


def data_row(
    condition: Condition,
    metric_id: str,
    agg: metrics.SeedAggregate | None,
    paper_value: PaperValue | None = None,
) -> tuple[Cell, ...]:
    """One CSV row of :data:`CSV_COLUMNS`: a condition's ``metric_id`` over its seeds."""
    metric = METRICS[metric_id]
    seeds = " ".join(str(seed) for seed in condition.seeds_with(metric_id))
    stats: tuple[Cell, ...] = (
        (agg.n, seeds, agg.mean, agg.std, agg.iqm, agg.iqm_ci_low, agg.iqm_ci_high)
        if agg is not None
        else (0, "", None, None, None, None, None)
    )
    return (
        metric.id,
        metric.unit,
        condition.label,
        condition.algo,
        condition.sharing,
        *(condition.value(f) for f in _CSV_FIELDS),
        *stats,
        None if paper_value is None else paper_value.mean,
        None if paper_value is None else paper_value.std,
    )
