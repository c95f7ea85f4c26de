"""Tables every experiment gets, and the studies' comparison per setting (beyond the paper).

:func:`adaptation_table` (adaptation after each shift) and :func:`stale_case_table` (how long
stale cases steer agents into new obstacles) for every experiment; :func:`improvement_table`,
the probability of improvement of D²CBRL-DQN over each learner of a setting (the fields of a
page's :attr:`~d2cbrl.catalog.page.Page.settings`), for the studies that declare settings.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from d2cbrl import metrics
from d2cbrl.catalog.page import Match
from d2cbrl.config import CASE_LEARNERS
from d2cbrl.report.cells import CSV_COLUMNS, DASH, data_row, mean_std_text, num, seed_count
from d2cbrl.report.conditions import Condition, ExperimentResults, algo_label, matches
from d2cbrl.report.measures import ADAPTATION_METRICS, IMPROVEMENT_METRICS, METRICS, Metric
from d2cbrl.report.stats import BOOTSTRAP_RESAMPLES, aggregate, bootstrap_rng
from d2cbrl.report.table import Cell, Table

__all__ = [
    "AFTER_SHIFT_TABLES",
    "adaptation_table",
    "improvement_table",
    "setting_of",
    "settings_of",
    "stale_case_table",
]


_SETTING_TEXT: dict[str, Callable[[object], str]] = {
    "env.global_coords": lambda v: "coords" if v else "no coords",
    "env.n_agents": lambda v: f"N={v}",
    "env.shift_schedule": lambda v: str(v).replace("_", " "),
    "cbr.on_collision": str,  # keep (the paper's) or distrust
    "env.pogema.targets": lambda v: "per-agent targets" if v == "per_agent" else "shared target",
}


def _setting_text(field: str, value: object) -> str:
    """``no coords``, ``N=4``, ``target only``, ``per-agent targets``; other fields as
    ``field=value``."""
    text = _SETTING_TEXT.get(field)
    return f"{field}={value}" if text is None else text(value)


def setting_of(condition: Condition, fields: Sequence[str]) -> str:
    """The setting a condition belongs to, as text (``no coords, N=2``; ``target only``)."""
    return ", ".join(_setting_text(f, condition.value(f)) for f in fields)


def _improvement_cell(
    metric: Metric, pairs: Sequence[tuple[Condition, Condition]]
) -> tuple[str, float | None, float | None, float | None]:
    """P(better > other) on ``metric`` over seeds, averaged over the (better, other) pairs of
    ``pairs`` (one per setting; rliable's average over tasks), as text and as (estimate,
    CI low, high)."""
    tasks = []
    for better, other in pairs:
        x = list(better.values(metric.id))
        y = list(other.values(metric.id))
        if not x or not y:
            return DASH, None, None, None
        tasks.append((x, y))
    estimate = metrics.average_probability_of_improvement(tasks)
    rng = bootstrap_rng(metric.id, "\n\n".join(f"{a.uid}\n{b.uid}" for a, b in pairs))
    low, high = metrics.average_probability_of_improvement_ci(
        tasks, rng, n_resamples=BOOTSTRAP_RESAMPLES
    )
    return f"{estimate:.2f} [{low:.2f}, {high:.2f}]", estimate, low, high


def improvement_table(
    experiment: ExperimentResults,
    name: str,
    title: str,
    *,
    algo: str = "d2cbrl",
    within: Sequence[str] = ("env.global_coords", "env.n_agents"),
    where: Match | None = None,
    overall_only: bool = False,
) -> Table:
    """The probability of improvement of ``algo`` (with sharing) over each other condition
    with the same values of the ``within`` fields (rliable's P(X > Y) over seeds, with a 95 %
    percentile-bootstrap CI), on :data:`IMPROVEMENT_METRICS`; where there are several
    settings, also over all of them per other learner (rliable's average probability of
    improvement over tasks, the bootstrap stratified by setting). ``where``: only the
    conditions that match it; ``overall_only``: only the rows over all settings."""
    groups: dict[tuple[object, ...], list[Condition]] = {}
    for condition in experiment.conditions:
        if where and not matches(condition, where):
            continue
        groups.setdefault(tuple(condition.value(f) for f in within), []).append(condition)
    header = ["Setting", f"{algo_label(algo)} vs.", "Seeds"]
    header += [f"P(better): {METRICS[m].label}" for m in IMPROVEMENT_METRICS]
    rows: list[tuple[str, ...]] = []
    data: list[tuple[Cell, ...]] = []
    starts: list[int] = []
    # versus label → the (ours, theirs) pair of every setting, for the average over settings
    across: dict[str, list[tuple[Condition, Condition]]] = {}
    settings = 0
    for key, conditions in groups.items():
        mine = [c for c in conditions if c.algo == algo and c.sharing]
        if len(mine) != 1:
            continue
        settings += 1
        setting = ", ".join(_setting_text(f, v) for f, v in zip(within, key, strict=True))
        if not overall_only:
            starts.append(len(rows))
        for other in conditions:
            if other is mine[0]:
                continue
            versus = algo_label(other.algo, other.sharing)
            across.setdefault(versus, []).append((mine[0], other))
            if overall_only:
                continue
            cells = [_improvement_cell(METRICS[m], [(mine[0], other)]) for m in IMPROVEMENT_METRICS]
            seeds = f"{len(mine[0].runs)} vs {len(other.runs)}"
            rows.append((setting, versus, seeds, *(c[0] for c in cells)))
            for metric_id, (_, estimate, low, high) in zip(IMPROVEMENT_METRICS, cells, strict=True):
                data.append((setting, algo, other.label, metric_id, estimate, low, high))
    if settings > 1:
        setting = f"all {settings} settings"
        starts.append(len(rows))
        for versus, pairs in across.items():
            if len(pairs) != settings:
                continue  # not in every setting: no average over all of them
            cells = [_improvement_cell(METRICS[m], pairs) for m in IMPROVEMENT_METRICS]
            counts = [f"{len(a.runs)} vs {len(b.runs)}" for a, b in pairs]
            same = len(set(counts)) == 1
            seeds = f"{len(counts)} × ({counts[0]})" if same else " + ".join(counts)
            rows.append((setting, versus, seeds, *(c[0] for c in cells)))
            for metric_id, (_, estimate, low, high) in zip(IMPROVEMENT_METRICS, cells, strict=True):
                data.append((setting, algo, versus, metric_id, estimate, low, high))
    return Table(
        name=name,
        title=title,
        header=tuple(header),
        align="llr" + "l" * len(IMPROVEMENT_METRICS),
        rows=tuple(rows),
        data_header=("setting", "algo", "versus", "metric", "probability", "ci_low", "ci_high"),
        data=tuple(data),
        notes=(
            f"P(better) = P(X > Y): the share of (seed of {algo_label(algo)}, seed of the "
            "other) pairs where ours is higher, ties counting ½ (rliable); 0.5 = no "
            f"difference. 95 % percentile-bootstrap CI ({BOOTSTRAP_RESAMPLES} resamples of "
            "each condition's seeds, independently). 'All settings': the mean of the "
            "settings' P(better) (rliable's average over tasks), each resample drawing every "
            "setting's seeds anew.",
        ),
        group_starts=tuple(starts),
    )


def _shift_count(condition: Condition) -> str:
    """The shifts per run of a condition ("9"; "8–9" when its seeds differ; "0")."""
    counts = sorted({int(run.table["layout"].max()) for run in condition.runs})
    return str(counts[0]) if len(counts) == 1 else f"{counts[0]}–{counts[-1]}"


def adaptation_table(experiment: ExperimentResults, name: str, title: str) -> Table:
    """Adaptation after each shift (docs/design.md#adaptation; beyond the paper): one row per
    condition, every
    column mean ± std over seeds of a per-run mean over the (agent, shift) pairs of
    :func:`d2cbrl.metrics.adaptation_after_shift` and :func:`~d2cbrl.metrics.post_shift_anatomy`.
    IQMs and CIs are in the CSV."""
    columns = [METRICS[m] for m in ADAPTATION_METRICS]
    rows: list[tuple[str, ...]] = []
    data: list[tuple[Cell, ...]] = []
    for condition in experiment.conditions:
        aggs = [aggregate(condition, m.id) for m in columns]
        rows.append(
            (
                condition.label,
                seed_count(aggs),
                _shift_count(condition),
                *(mean_std_text(agg, m.digits) for agg, m in zip(aggs, columns, strict=True)),
            )
        )
        data += [data_row(condition, m.id, agg) for agg, m in zip(aggs, columns, strict=True)]
    window = metrics.POST_SHIFT_EPISODES
    return Table(
        name=name,
        title=title,
        header=(
            "Condition",
            "Seeds",
            "Shifts",
            "Recovery (episodes)",
            "Zero-shot success (%)",
            "AUC20 success (%)",
            "Collisions / episode",
            "From cases (%)",
        ),
        align="lrrlllll",
        rows=tuple(rows),
        data_header=CSV_COLUMNS,
        data=tuple(data),
        notes=(
            "Per run, the mean over every agent and shift (layouts after the first); then mean "
            "± sample std over seeds (IQM with a 95 % bootstrap CI in the CSV). Not in the paper.",
            "Recovery: episodes from the shift until the success rate over the last 10 episodes "
            "reaches 0.8 (censored at the layout's length). Zero-shot: success in the first "
            f"episode after the shift. AUC20: mean success over the first {metrics.AUC_EPISODES} "
            "episodes after it (all of them in a shorter layout).",
            f"Collisions / episode and From cases: over the first {window} episodes after each "
            "shift; From cases is the share of those collisions on steps whose action came from a "
            "case (— : no collision, or runs written before `case_collisions` existed).",
        ),
    )


def _bin_label(first: int, last: int | None) -> str:
    if last is None:
        return f"{first}+"
    return str(first) if first == last else f"{first}–{last}"


#: The after-shift tables of every experiment with a case learner: (file-name suffix, episode
#: column, what the title calls it, what the notes say it shows).
AFTER_SHIFT_TABLES: tuple[tuple[str, str, str, str], ...] = (
    (
        "stale_cases",
        "case_collisions",
        "Collisions on a case's action",
        "Collisions on steps whose action came from a case. How long stale cases keep steering "
        "agents into new obstacles.",
    ),
    (
        "stale_reuse",
        "n_case_stale",
        "Steps acted on a stale case",
        "Steps whose action came from a case produced before the layout began (a case of the "
        "world before the shift). How long stale cases keep being retrieved and reused.",
    ),
    (
        "stale_held",
        "stale_cases_held",
        "Stale cases held",
        "Cases produced before the layout began that the agent's base (DQN_Sh(CBR): the "
        "shared base) still holds at the episode's end: how fast Revise (δ⁻, δ⁰) and Retain's "
        "θ_min purge them — one base revised by every agent's outcome against N bases revised "
        "by one each.",
    ),
)


def stale_case_table(
    experiment: ExperimentResults,
    name: str,
    title: str,
    column: str = "case_collisions",
    what: str = AFTER_SHIFT_TABLES[0][3],
) -> Table:
    """How a post-shift effect lasts (beyond the paper): per condition with a case memory, the
    episode ``column`` per agent-episode by episode after each shift
    (:func:`d2cbrl.metrics.by_episode_after_shift` over :data:`~d2cbrl.metrics.POST_SHIFT_BINS`),
    mean ± sample std over seeds of the per-run value; ``what`` says what the column shows.
    Runs written before ``column`` existed are left out (no rows when none has it)."""
    bins = metrics.POST_SHIFT_BINS
    rows: list[tuple[str, ...]] = []
    data: list[tuple[Cell, ...]] = []
    for condition in experiment.conditions:
        if condition.algo not in CASE_LEARNERS:
            continue
        per_run = [
            metrics.by_episode_after_shift(run.table, column, bins)
            for run in condition.runs
            if run.table.has(column)
        ]
        if not per_run:
            continue
        values = np.array(per_run)  # (seeds, bins)
        cells = []
        for k in range(len(bins)):
            finite = values[:, k][np.isfinite(values[:, k])]
            if finite.size == 0:
                cells.append(DASH)
                continue
            mean, std = metrics.mean_std(finite)
            cells.append(f"{num(mean, 1)} ± {num(std, 1)}" if finite.size > 1 else num(mean, 1))
            data.append((condition.label, _bin_label(*bins[k]), int(finite.size), mean, std))
        rows.append((condition.label, str(len(per_run)), *cells))
    return Table(
        name=name,
        title=title,
        header=("Condition", "Seeds", *(f"ep. {_bin_label(*b)}" for b in bins)),
        align="lr" + "r" * len(bins),
        rows=tuple(rows),
        data_header=("condition", "episodes_after_shift", "seeds", "mean", "std"),
        data=tuple(data),
        notes=(
            f"{what} Per agent and episode, by episode after each shift (1 = the first episode "
            "on the new layout; every layout after the first, every agent); per run the mean "
            "over those episodes, then mean ± sample std over seeds. Not in the paper; "
            "learners without cases are not shown.",
        ),
    )


def settings_of(
    conditions: Sequence[Condition], fields: Sequence[str]
) -> dict[str, list[Condition]]:
    """The conditions per setting (:func:`setting_of`), settings in order of first appearance."""
    panels: dict[str, list[Condition]] = {}
    for condition in conditions:
        panels.setdefault(setting_of(condition, fields), []).append(condition)
    return panels
