"""The README's results tables of Experiment 1 and of the studies (:mod:`.readme` places
them between the README's markers)."""

from __future__ import annotations

from collections.abc import Sequence

from d2cbrl import metrics
from d2cbrl.catalog import paper
from d2cbrl.catalog.page import ALGO_LABELS, learner
from d2cbrl.report.cells import DASH, mean_std_text, num, seed_count
from d2cbrl.report.conditions import ExperimentResults, find
from d2cbrl.report.measures import METRICS
from d2cbrl.report.stats import aggregate
from d2cbrl.report.table import Table

__all__ = ["STUDY_README_METRICS", "readme_exp1_table", "readme_study_table"]


def _short(agg: metrics.SeedAggregate | None) -> str:
    if agg is None:
        return DASH
    if agg.n == 1:  # no spread from one seed
        return f"{num(agg.mean, 1)} (1 seed)"
    return f"{num(agg.mean, 1)} ± {num(agg.std, 1)}"


def readme_exp1_table(
    coords: ExperimentResults | None, nocoords: ExperimentResults | None
) -> Table:
    """Experiment 1 as the README shows it: per algorithm, success % and average reward
    (mean ± sample std over seeds) with and without coordinates, the paper's beside each."""
    settings = ((coords, paper.TABLE_I), (nocoords, paper.TABLE_II))
    rows = []
    for algo, label in ALGO_LABELS.items():
        if algo not in paper.TABLE_I:
            continue  # the sharing baselines beyond the paper are not in Experiment 1
        row = [label]
        for experiment, published in settings:
            condition = None if experiment is None else find(experiment.conditions, learner(algo))
            row += [
                _short(None if condition is None else aggregate(condition, m))
                for m in ("success_rate", "average_reward")
            ]
            p = published[algo]
            row.append(f"{p.success_rate.mean:g}, {p.avg_reward.mean:g}")
        rows.append(tuple(row))
    return Table(
        name="readme_exp1",
        title="Experiment 1 (README)",
        header=(
            "algorithm",
            "coords: success %",
            "coords: avg reward",
            "paper: success %, reward",
            "no coords: success %",
            "no coords: avg reward",
            "paper: success %, reward",
        ),
        align="lrrrrrr",
        rows=tuple(rows),
        data_header=(),
        data=(),
    )


#: The columns of every study's README table (then each study's own,
#: :attr:`~d2cbrl.catalog.page.Page.readme_metrics`).
STUDY_README_METRICS: tuple[str, ...] = (
    "success_rate",
    "average_reward",
    "recovery_after_shift",
    "success_auc20_after_shift",
)


def readme_study_table(experiment: ExperimentResults, extra: Sequence[str] = ()) -> Table:
    """A study as the README shows it: one row per condition, its seeds, and mean ± sample std
    over seeds of :data:`STUDY_README_METRICS` and ``extra`` (the study's own columns); one
    seed's value alone."""
    metric_ids = (*STUDY_README_METRICS, *extra)
    rows = []
    for condition in experiment.conditions:
        aggs = [aggregate(condition, m) for m in metric_ids]
        rows.append((condition.label, seed_count(aggs), *(mean_std_text(a, 1) for a in aggs)))
    return Table(
        name=f"readme_{experiment.name}",
        title=f"{experiment.name} (README)",
        header=("condition", "seeds", *(METRICS[m].label for m in metric_ids)),
        align="lr" + "r" * len(metric_ids),
        rows=tuple(rows),
        data_header=(),
        data=(),
    )
