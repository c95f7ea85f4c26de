"""Tables: our numbers over seeds beside the paper's, as Markdown, CSV and LaTeX.

Every cell aggregates one metric over the seeds of one condition (docs/design.md#statistics): mean ±
*sample*
std (as the paper reports) and the interquartile mean with a 95 % percentile-bootstrap CI
(:func:`d2cbrl.metrics.aggregate_over_seeds`). The bootstrap draws from a generator seeded by
the metric and the condition (:func:`bootstrap_rng`), so a cell's CI is the same whatever else
the results folder holds, and building twice gives the same bytes.

A :class:`Table` carries two grids: ``rows`` (formatted text, for Markdown and LaTeX) and
``data`` (plain numbers, one tidy row per condition and metric, for CSV).

=====================  ====================================================================
builder                what
=====================  ====================================================================
:func:`paper_table`    Table I / II: per algorithm, every metric, ours and the paper's
:func:`claims_table`   the relative claims of the paper's text (−71.7 % steps, …) vs. ours
:func:`fig5_table`     Fig. 5: stored cases, reward, success per algorithm × δ⁰
:func:`fig5_claims`    Fig. 5's 125.3 → 41.3 (3.03×) stored-case reduction vs. ours
:func:`decay_levels_table`  Fig. 5's δ⁰ ∈ {0, 0.3} beside other experiments' runs of the setting
:func:`fig6_table`     Fig. 6: reward and success per N × G, with / without sharing
:func:`fig6_claims`    Fig. 6's "consistent gains, growing with N and G" over the cells
:func:`summary_table`  any other experiment: every metric per condition
:func:`adaptation_table`  every experiment: adaptation after each shift per condition (beyond the
paper)
=====================  ====================================================================

:func:`readme_exp1_table` is Experiment 1 as the README's results table shows it.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import re
import zlib
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
import pandas as pd

from d2cbrl import metrics
from d2cbrl.cbr import case_bytes, problem_bytes
from d2cbrl.report import paper
from d2cbrl.report.conditions import (
    ALGO_LABELS,
    Condition,
    ConditionKey,
    ExperimentResults,
    Run,
    algo_label,
)

__all__ = [
    "ADAPTATION_METRICS",
    "BOOTSTRAP_RESAMPLES",
    "CSV_COLUMNS",
    "IMPROVEMENT_STUDIES",
    "METRICS",
    "ClaimRow",
    "Metric",
    "Table",
    "adaptation_table",
    "aggregate",
    "bootstrap_rng",
    "claims_table",
    "conditions_table",
    "decay_levels_table",
    "fig5_claims",
    "fig5_table",
    "fig6_claims",
    "fig6_table",
    "improvement_table",
    "latex_escape",
    "paper_table",
    "readme_exp1_table",
    "render_csv",
    "render_latex",
    "render_markdown",
    "setting_of",
    "study_improvement_name",
    "study_improvement_table",
    "summary_table",
]

#: Resamples per bootstrap CI (rliable's default is 2000 too).
BOOTSTRAP_RESAMPLES = 2000
_BOOTSTRAP_SEED = 20_240_611  # arbitrary, fixed: the report is deterministic
_DASH = "—"
Cell = str | float | int | bool | None


# ---------------------------------------------------------------------------------------------
# Metrics per run
# ---------------------------------------------------------------------------------------------


class Metric(NamedTuple):
    """One per-run number that the tables aggregate over seeds."""

    id: str  # summary.json key (or a name for a derived one)
    label: str
    unit: str
    digits: int  # decimals of the mean; the std gets one fewer, as in the paper's tables
    per_run: Callable[[Run], float | None]


def _from_summary(key: str, scale: float = 1.0) -> Callable[[Run], float | None]:
    def value(run: Run) -> float | None:
        raw = run.value(key)
        return None if raw is None else raw * scale

    return value


def _episode_length(run: Run) -> float | None:
    return metrics.average_episode_length(run.table)


# From the episode table, not summary.json: runs finished before these keys existed report too.
def _zero_shot(run: Run) -> float | None:
    value = metrics.average_adaptation_after_shift(run.table).zero_shot
    return None if value is None else 100.0 * value


def _auc20(run: Run) -> float | None:
    value = metrics.average_adaptation_after_shift(run.table).auc20
    return None if value is None else 100.0 * value


def _post_shift_collisions(run: Run) -> float | None:
    return metrics.average_post_shift_anatomy(run.table).collisions


def _post_shift_case_share(run: Run) -> float | None:
    value = metrics.average_post_shift_anatomy(run.table).case_collision_share
    return None if value is None else 100.0 * value


def _case_kib(run: Run) -> float:
    """KiB of one case of this run (:func:`d2cbrl.cbr.case_bytes`)."""
    env = run.config.env
    return case_bytes(env.view_size, env.global_coords) / 1024


def _stored_kib(key: str) -> Callable[[Run], float | None]:
    def value(run: Run) -> float | None:
        cases = run.value(key)
        return None if cases is None else cases * _case_kib(run)

    return value


#: Bytes of a broadcast transition besides its two views: action, reward, terminated,
#: from_case and steps_to_go, at 8 bytes each (the convention of a case's fields).
TRANSITION_FIELD_BYTES = 5 * 8


def _transition_kib(run: Run) -> float:
    """KiB of one transition shared replay broadcasts: the view before and after the step
    (with their positions under global coordinates) plus :data:`TRANSITION_FIELD_BYTES`."""
    env = run.config.env
    return (2 * problem_bytes(env.view_size, env.global_coords) + TRANSITION_FIELD_BYTES) / 1024


def _sent_kib_bound(run: Run) -> float | None:
    """Upper bound of the KiB the team broadcasts per episode (beyond the paper), from the episode
    table: each broadcast carries the sender's loop-erased trajectory, at most its episode
    length in cases (and at most the channel's case budget); shared replay's carries the
    sender's episode as transitions, exactly that many."""
    table, budget = run.table, run.config.channel.case_budget
    items = table["length"] if budget is None else np.minimum(table["length"], budget)
    n_episodes = len(np.unique(table["episode"]))
    size = _transition_kib(run) if run.config.algo == "shared_replay" else _case_kib(run)
    return float((table["messages_sent"] * items).sum()) * size / n_episodes


#: The metrics of the tables, by id. Success rate is in percent, as the paper prints it.
METRICS: dict[str, Metric] = {
    m.id: m
    for m in (
        Metric("average_reward", "Avg Reward", "reward", 2, _from_summary("average_reward")),
        Metric(
            "average_steps_to_convergence",
            "Avg Steps to Convergence",
            "steps",
            2,
            _from_summary("average_steps_to_convergence"),
        ),
        Metric("average_episode_length", "Avg Episode Length", "steps", 2, _episode_length),
        Metric("success_rate", "Success Rate (%)", "%", 2, _from_summary("success_rate", 100.0)),
        Metric(
            "recovery_after_shift",
            "Recovery after Shift (episodes)",
            "episodes",
            1,
            _from_summary("recovery_after_shift"),
        ),
        Metric(
            "stored_cases", "Stored Cases (per agent)", "cases", 1, _from_summary("stored_cases")
        ),
        Metric(
            "stored_cases_team",
            "Stored Cases (team)",
            "cases",
            1,
            _from_summary("stored_cases_team"),
        ),
        Metric("stored_kib", "Stored KiB (per agent)", "KiB", 1, _stored_kib("stored_cases")),
        Metric("stored_kib_team", "Stored KiB (team)", "KiB", 1, _stored_kib("stored_cases_team")),
        Metric("sent_kib_bound", "Sent KiB / episode (≤)", "KiB", 2, _sent_kib_bound),
        Metric(
            "zero_shot_success_after_shift",
            "Zero-shot Success after Shift (%)",
            "%",
            1,
            _zero_shot,
        ),
        Metric("success_auc20_after_shift", "AUC20 Success after Shift (%)", "%", 1, _auc20),
        Metric(
            "post_shift_collisions",
            "Post-shift Collisions (per episode)",
            "collisions",
            3,
            _post_shift_collisions,
        ),
        Metric(
            "post_shift_case_collision_share",
            "Post-shift Collisions from Cases (%)",
            "%",
            1,
            _post_shift_case_share,
        ),
    )
}

#: The columns of :func:`adaptation_table`, in order.
ADAPTATION_METRICS: tuple[str, ...] = (
    "recovery_after_shift",
    "zero_shot_success_after_shift",
    "success_auc20_after_shift",
    "post_shift_collisions",
    "post_shift_case_collision_share",
)

_TABLE_METRICS = (
    "average_reward",
    "average_steps_to_convergence",
    "average_episode_length",
    "success_rate",
    "recovery_after_shift",
)


def bootstrap_rng(metric_id: str, condition_uid: str) -> np.random.Generator:
    """The generator of one cell's bootstrap: seeded by the metric and the condition only."""
    digest = zlib.crc32(f"{metric_id}\n{condition_uid}".encode())
    return np.random.default_rng([_BOOTSTRAP_SEED, digest])


def aggregate(condition: Condition, metric: Metric) -> metrics.SeedAggregate | None:
    """``metric`` over the condition's seeds (in seed order); None if no seed has a value."""
    values = tuple(v for run in condition.runs if (v := metric.per_run(run)) is not None)
    if not values:
        return None
    return _aggregate(metric.id, condition.uid, values)


@functools.lru_cache(maxsize=4096)
def _aggregate(metric_id: str, uid: str, values: tuple[float, ...]) -> metrics.SeedAggregate:
    # Cached: the tables, the claims and the figures ask for the same cells, and a bootstrap
    # of 2000 resamples is the report's main cost. The arguments determine the result.
    rng = bootstrap_rng(metric_id, uid)
    return metrics.aggregate_over_seeds(values, rng, n_resamples=BOOTSTRAP_RESAMPLES)


# ---------------------------------------------------------------------------------------------
# The table model and its three renderings
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Table:
    """A table to write as ``<name>.md``, ``<name>.csv`` and ``<name>.tex``."""

    name: str  # file stem: "table1", "fig5_table", …
    title: str
    header: tuple[str, ...]
    align: str  # one of "l" / "r" per column
    rows: tuple[tuple[str, ...], ...]  # display text
    data_header: tuple[str, ...]
    data: tuple[tuple[Cell, ...], ...]  # plain values, for the CSV
    notes: tuple[str, ...] = ()
    group_starts: tuple[int, ...] = ()  # display rows that begin a new block (a rule before)

    def __post_init__(self) -> None:
        if len(self.align) != len(self.header):
            raise ValueError(f"align {self.align!r} must have one letter per header column")
        for row in self.rows:
            if len(row) != len(self.header):
                raise ValueError(f"table {self.name}: row {row} does not match the header")
        for values in self.data:
            if len(values) != len(self.data_header):
                raise ValueError(f"table {self.name}: data row {values} does not match its header")


def _frame(header: Sequence[str], rows: Sequence[Sequence[Cell]]) -> pd.DataFrame:
    return pd.DataFrame(list(rows), columns=list(header), dtype=object)


def render_markdown(table: Table, *, title: bool = True) -> str:
    """GitHub-flavoured Markdown (``DataFrame.to_markdown``): optional ``### title``, the
    table, then its notes."""
    escaped = [[c.replace("|", "\\|") for c in row] for row in table.rows]
    text = _frame([h.replace("|", "\\|") for h in table.header], escaped).to_markdown(
        index=False,
        tablefmt="pipe",
        colalign=["left" if a == "l" else "right" for a in table.align],
        disable_numparse=True,  # the cells are formatted already
    )
    lines = [f"### {table.title}", ""] if title else []
    lines.append(text)
    if table.notes:
        lines.append("")
        lines += [f"{note}  " for note in table.notes[:-1]] + [table.notes[-1]]
    return "\n".join(lines) + "\n"


def _csv_value(value: Cell) -> Cell:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)  # shortest exact round trip
    return value


def render_csv(table: Table) -> str:
    """The ``data`` grid as CSV (``\\n`` line ends; floats exact; missing values empty)."""
    rows = [[_csv_value(v) for v in row] for row in table.data]
    text: str = _frame(table.data_header, rows).to_csv(index=False, lineterminator="\n", na_rep="")
    return text


_LATEX_SPECIAL = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "±": r"$\pm$",
    "²": r"$^2$",
    "⁰": r"$^0$",
    "⁺": r"$^+$",
    "⁻": r"$^-$",
    "δ": r"$\delta$",
    "θ": r"$\theta$",
    "ε": r"$\varepsilon$",
    "×": r"$\times$",
    "→": r"$\to$",
    "−": r"$-$",
    "—": "---",
    "“": "``",
    "”": "''",
    "–": "--",
    "…": r"\ldots{}",
    "†": r"$^\dagger$",
    "≥": r"$\geq$",
    "≤": r"$\leq$",
}


def latex_escape(text: str) -> str:
    """``text`` as LaTeX text: specials escaped, the report's Unicode symbols as math."""
    escaped = "".join(_LATEX_SPECIAL.get(ch, ch) for ch in text)
    escaped = re.sub(r"(?<!\\)\$\$", "", escaped)  # adjacent math pieces merge: $\delta^0$
    return re.sub(r"(?<![\w$-])-(?=\d)", "$-$", escaped)  # a minus sign, not a hyphen


def render_latex(table: Table) -> str:
    """A booktabs ``tabular`` (``DataFrame.to_latex``; needs ``\\usepackage{booktabs}``), a
    rule between blocks; title and notes as comments."""
    escaped = [[latex_escape(c) for c in row] for row in table.rows]
    tex = _frame([latex_escape(h) for h in table.header], escaped).to_latex(
        index=False, column_format=table.align, escape=False
    )
    lines = tex.splitlines()
    first_row = lines.index("\\midrule") + 1
    for i in sorted((i for i in table.group_starts if i > 0), reverse=True):
        lines.insert(first_row + i, "\\midrule")
    comments = [f"% {table.title}", "% Generated by `d2cbrl report`; needs \\usepackage{booktabs}."]
    return "\n".join([*comments, *(f"% {note}" for note in table.notes), *lines]) + "\n"


# ---------------------------------------------------------------------------------------------
# Formatting
# ---------------------------------------------------------------------------------------------


def _num(value: float, digits: int) -> str:
    text = f"{value:.{digits}f}"
    return text[1:] if re.fullmatch(r"-0\.?0*", text) else text  # no "-0.00"


def _mean_std(agg: metrics.SeedAggregate | None, digits: int) -> str:
    """Mean ± sample std, or the value alone from one seed (no spread; the tables that use it
    have a seeds column)."""
    if agg is None:
        return _DASH
    if agg.n == 1:
        return _num(agg.mean, digits)
    return f"{_num(agg.mean, digits)} ± {_num(agg.std, max(digits - 1, 1))}"


def _iqm_ci(agg: metrics.SeedAggregate | None, digits: int) -> str:
    if agg is None:
        return _DASH
    low, high = _num(agg.iqm_ci_low, digits), _num(agg.iqm_ci_high, digits)
    return f"{_num(agg.iqm, digits)} [{low}, {high}]"


def _paper_text(value: paper.PaperValue | None, mark: str = "") -> str:
    if value is None:
        return _DASH
    if value.std is None:
        return f"{value.mean:g}{mark}"
    return f"{value.mean:g} ± {value.std:g}{mark}"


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


def _data_row(
    condition: Condition,
    metric: Metric,
    agg: metrics.SeedAggregate | None,
    paper_value: paper.PaperValue | None = None,
) -> tuple[Cell, ...]:
    k = condition.key
    seeds = " ".join(str(run.seed) for run in condition.runs if metric.per_run(run) is not None)
    stats: tuple[Cell, ...] = (
        (agg.n, seeds, agg.mean, agg.std, agg.iqm, agg.iqm_ci_low, agg.iqm_ci_high)
        if agg is not None
        else (0, "", None, None, None, None, None)
    )
    return (
        metric.id,
        metric.unit,
        condition.label,
        k.algo,
        k.sharing,
        k.global_coords,
        k.n_agents,
        k.grid_size,
        k.delta_zero,
        *stats,
        None if paper_value is None else paper_value.mean,
        None if paper_value is None else paper_value.std,
    )


_STATS_NOTE = (
    "Ours: mean ± sample std over seeds; IQM = interquartile mean with a 95 % "
    f"percentile-bootstrap CI ({BOOTSTRAP_RESAMPLES} resamples). Seeds: finished runs with a value."
)


def _seed_count(aggs: Sequence[metrics.SeedAggregate | None]) -> str:
    counts = sorted({a.n for a in aggs if a is not None})
    return "/".join(map(str, counts)) if counts else "0"


def _long_table(
    name: str,
    title: str,
    conditions: Sequence[Condition],
    metric_ids: Sequence[str],
    *,
    first_column: str = "Condition",
    paper_values: Callable[[Condition, str], tuple[paper.PaperValue | None, str]] | None = None,
    notes: Sequence[str] = (),
) -> Table:
    """Rows grouped by metric, one per condition: mean ± std, IQM [CI], and the paper's."""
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
            agg = aggregate(condition, metric)
            value, mark = (None, "") if paper_values is None else paper_values(condition, metric_id)
            row = [
                metric.label if i == 0 else "",
                condition.label,
                str(0 if agg is None else agg.n),
                _mean_std(agg, metric.digits),
                _iqm_ci(agg, metric.digits),
            ]
            if paper_values is not None:
                row.append(_paper_text(value, mark))
            rows.append(tuple(row))
            data.append(_data_row(condition, metric, agg, value))
    return Table(
        name=name,
        title=title,
        header=tuple(header),
        align="llr" + "l" * (len(header) - 3),
        rows=tuple(rows),
        data_header=CSV_COLUMNS,
        data=tuple(data),
        notes=(_STATS_NOTE, *notes),
        group_starts=tuple(starts),
    )


# ---------------------------------------------------------------------------------------------
# Table I / II and the text's claims
# ---------------------------------------------------------------------------------------------

_AMBIGUOUS_STEPS = (
    "† The paper's “Avg Steps” is defined as steps to convergence (§VI-A (ii)), yet in both "
    "of its tables IDQN's Avg Reward ≈ −Avg Steps, as an average episode length would give; "
    "the paper's value is shown beside both of our readings."
)


def _unconverged_note(experiment: ExperimentResults) -> str:
    parts = []
    for condition in experiment.conditions:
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


def paper_table(experiment: ExperimentResults, name: str, title: str) -> Table:
    """Table I (``name="table1"``) or II (``"table2"``): every metric per algorithm, the paper's
    Avg Reward, Avg Steps and Success Rate beside ours."""
    published = paper.PAPER_TABLES[name]

    def paper_values(condition: Condition, metric_id: str) -> tuple[paper.PaperValue | None, str]:
        row = published.get(condition.key.algo) if condition.key.sharing else None
        if row is None:
            return None, ""
        if metric_id == "average_reward":
            return row.avg_reward, ""
        if metric_id in ("average_steps_to_convergence", "average_episode_length"):
            return row.avg_steps, " †"
        if metric_id == "success_rate":
            return row.success_rate, ""
        return None, ""

    return _long_table(
        name,
        title,
        experiment.conditions,
        _TABLE_METRICS,
        first_column="Algorithm",
        paper_values=paper_values,
        notes=(_AMBIGUOUS_STEPS, _unconverged_note(experiment)),
    )


def _find(experiment: ExperimentResults, algo: str, **key: object) -> Condition | None:
    """The single condition of ``algo`` (with sharing) matching ``key``; None if not exactly one."""
    found = [
        c
        for c in experiment.conditions
        if c.key.algo == algo
        and c.key.sharing
        and all(math.isclose(getattr(c.key, k), v) for k, v in key.items())  # type: ignore[arg-type]  # key values: numeric axis values
    ]
    return found[0] if len(found) == 1 else None


def _mean_of(condition: Condition | None, metric_id: str) -> float | None:
    if condition is None:
        return None
    agg = aggregate(condition, METRICS[metric_id])
    return None if agg is None else agg.mean


def _reduction(before: float | None, after: float | None) -> float | None:
    """Relative reduction in percent, 100 · (before − after) / before."""
    if before is None or after is None or before == 0:
        return None
    return 100.0 * (before - after) / before


def _difference(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None else a - b


def _ratio(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None or b == 0 else a / b


_UNIT_SUFFIX = {"%": " %", "pp": " pp", "×": "×", "reward": "", "episodes": " ep", "steps": ""}
_CLAIM_COLUMNS = (
    "claim",
    "unit",
    "paper_text",
    "paper_derived",
    "ours",
    "ci_low",
    "ci_high",
    "n_seeds",
    "holds",
)


class ClaimRow(NamedTuple):
    """One claim: the paper's text, the same quantity from the paper's own numbers, ours with
    its 95 % bootstrap CI over seeds, and whether the claim holds (:func:`claim_verdict`)."""

    claim: str
    unit: str  # "%", "pp", "×", "reward", "episodes" or "steps"
    paper_text: float | str | None  # the number as printed, or the text's words if none
    paper_derived: float | None  # computed from the paper's tables / printed values
    ours: float | None  # from our means over seeds
    ci_low: float | None = None
    ci_high: float | None = None
    n_seeds: int = 0  # seeds the CI is over (paired: seeds both settings have)
    holds: str = ""


#: Seeds (paired) a claim needs for a verdict: with two, a percentile bootstrap CI is the
#: seeds' range (three distinct resamples), far too confident for a 95 % statement.
MIN_SEEDS_FOR_VERDICT = 3

# What "no effect" is for each kind of claim; None: the claim is a value, not a comparison.
_NULL = {"reduction": 0.0, "difference": 0.0, "ratio": 1.0, "value": None}


def claim_verdict(
    claimed: float | None,
    low: float | None,
    high: float | None,
    n_seeds: int,
    null: float | None,
    direction: float = 1.0,
) -> str:
    """Whether a claim holds at 95 % confidence, from our bootstrap CI ``[low, high]``.

    A comparison (``null`` = its no-effect value, 0 or 1) holds when the CI lies on the
    claimed side of ``null`` (the side of ``claimed``; when the paper gives no number, above
    it for ``direction`` > 0 — "adapts faster" as a positive difference — and below it for
    ``direction`` < 0 — "slightly reduces"); the verdict then says whether the paper's value
    itself lies in our CI. A value claim (``null`` None) holds when the paper's value lies in
    our CI. Fewer than two seeds give no CI; with fewer than :data:`MIN_SEEDS_FOR_VERDICT` the
    percentile bootstrap is little more than the range of the seeds, so no verdict is given.
    """
    if low is None or high is None or n_seeds < MIN_SEEDS_FOR_VERDICT:
        return f"n/a (< {MIN_SEEDS_FOR_VERDICT} seeds)"
    inside = claimed is not None and low <= claimed <= high
    if null is None:
        return "yes (paper's value in CI)" if inside else "no (paper's value outside CI)"
    if claimed is None:
        side = 1.0 if direction > 0 else -1.0
    else:
        side = 1.0 if claimed >= null else -1.0
    near, far = (low, high) if side > 0 else (high, low)  # the CI's ends nearer / farther
    if side * (near - null) > 0:  # the whole CI on the claimed side
        if claimed is None:
            return "yes"
        return "yes (paper's value in CI)" if inside else "direction only"
    if side * (far - null) < 0:  # the whole CI on the other side
        return "no: the opposite holds"
    return "not shown (CI includes no effect)"


def _per_seed(condition: Condition | None, metric_id: str) -> dict[int, float]:
    if condition is None:
        return {}
    metric = METRICS[metric_id]
    return {run.seed: v for run in condition.runs if (v := metric.per_run(run)) is not None}


def _claim_statistic(kind: str) -> Callable[[np.ndarray, np.ndarray], float]:
    """The claim's number from two settings' per-seed values ``x`` (before / baseline) and
    ``y`` (after / ours)."""
    if kind == "reduction":
        return lambda x, y: 100.0 * (np.mean(x) - np.mean(y)) / np.mean(x)
    if kind == "difference":
        return lambda x, y: float(np.mean(y) - np.mean(x))
    if kind == "ratio":
        return lambda x, y: float(np.mean(x) / np.mean(y))
    return lambda x, y: float(np.mean(y))  # "value": y alone


def _claim(
    text: str,
    unit: str,
    kind: str,
    paper_text: float | str | None,
    paper_derived: float | None,
    baseline: Condition | None,
    ours: Condition | None,
    metric_id: str,
    ours_value: float | None,
    direction: float = 1.0,
) -> ClaimRow:
    """A claim row with the paired bootstrap CI (over the seeds both settings have) of
    ``kind`` ("reduction", "difference", "ratio" of ``baseline`` → ``ours``, or "value" of
    ``ours``) and its verdict; ``direction``: the claimed sign of the effect where the paper
    gives words, not a number (:func:`claim_verdict`). Ours is the same statistic over those
    paired seeds (so it lies in its CI while some settings miss seeds); ``ours_value`` is used
    only when no seed is paired."""
    y_seeds = _per_seed(ours, metric_id)
    x_seeds = y_seeds if kind == "value" else _per_seed(baseline, metric_id)
    seeds = sorted(set(x_seeds) & set(y_seeds))
    low = high = None
    statistic = _claim_statistic(kind)
    x = np.array([x_seeds[s] for s in seeds])
    y = np.array([y_seeds[s] for s in seeds])
    if seeds and not (
        kind in ("reduction", "ratio") and np.mean(x if kind == "reduction" else y) == 0
    ):
        uid = "" if ours is None else ours.uid
        rng = bootstrap_rng(f"claim:{text}:{metric_id}", uid)
        low, high = metrics.paired_bootstrap_ci(x, y, statistic, rng, BOOTSTRAP_RESAMPLES)
        ours_value = float(statistic(x, y))  # over the seeds its CI is over
    claimed = paper_text if isinstance(paper_text, float | int) else paper_derived
    holds = claim_verdict(
        None if claimed is None else float(claimed), low, high, len(seeds), _NULL[kind], direction
    )
    return ClaimRow(text, unit, paper_text, paper_derived, ours_value, low, high, len(seeds), holds)


def _claim_text(value: float | str | None, unit: str, digits: int | None = 2) -> str:
    """A claim's number with its unit; ``digits=None``: as the paper prints it (``:g``)."""
    if value is None:
        return _DASH
    if isinstance(value, str):
        return value
    sign = "+" if unit in ("pp", "reward", "episodes", "steps") and value > 0 else ""
    number = f"{value:g}" if digits is None else _num(value, digits)
    return f"{sign}{number}{_UNIT_SUFFIX[unit]}"


def _ci_text(row: ClaimRow) -> str:
    if row.ci_low is None or row.ci_high is None or row.n_seeds < 2:
        return _DASH
    low, high = _claim_text(row.ci_low, row.unit), _claim_text(row.ci_high, row.unit)
    return f"[{low}, {high}] ({row.n_seeds} seeds)"


def _claims(name: str, title: str, rows: Sequence[ClaimRow], derived_header: str) -> Table:
    return Table(
        name=name,
        title=title,
        header=("Claim", "Paper (text)", derived_header, "Ours", "Ours, 95 % CI", "Holds?"),
        align="lrrrrl",
        rows=tuple(
            (
                r.claim,
                _claim_text(r.paper_text, r.unit, None),
                _claim_text(r.paper_derived, r.unit),
                _claim_text(r.ours, r.unit),
                _ci_text(r),
                r.holds or _DASH,
            )
            for r in rows
        ),
        data_header=_CLAIM_COLUMNS,
        data=tuple(tuple(r) for r in rows),
        notes=(
            "Ours: from the means over the seeds both settings hold (those of the table "
            "above once every setting has all its seeds). CI: percentile bootstrap over "
            "seeds, paired (a resample keeps each seed's runs of both settings together: they "
            "meet the same layouts). Holds?: a comparison holds when its CI lies on the "
            "claimed side of no effect (then: is the paper's value in our CI?); a value claim "
            f"when the paper's value lies in our CI; a verdict needs ≥ {MIN_SEEDS_FOR_VERDICT} "
            "paired seeds.",
        ),
    )


def claims_table(experiment: ExperimentResults, name: str, title: str) -> Table:
    """The claims of the paper's Section VI-B about Table I (``"table1"``) or II, vs. ours,
    each with our 95 % CI and whether it holds (:func:`claim_verdict`).

    The text's relative claims (steps reduction on both readings of "Avg Steps", the reward
    "flip", the success gain); the orderings of the table (D²CBRL-DQN above DQN_Sh(CBR)
    above IDQN in reward and success rate); and the faster adaptation after each shift that
    Figs. 3–4 illustrate (fewer recovery episodes than each baseline). "Paper (from its
    Table …)" recomputes each claim from the table, which the text does not always match
    (71.65 % vs. 71.7 %).
    """
    claims = {c.id: c for c in paper.CLAIMS[name]}
    published = paper.PAPER_TABLES[name]
    idqn, shared, d2 = (_find(experiment, a) for a in ("idqn", "dqn_sh_cbr", "d2cbrl"))
    p_idqn, p_shared, p_d2 = published["idqn"], published["dqn_sh_cbr"], published["d2cbrl"]
    steps = claims["steps_reduction"]
    rows = [
        _claim(
            f"{steps.text} — ours as {reading}",
            "%",
            "reduction",
            steps.value,
            _reduction(p_idqn.avg_steps.mean, p_d2.avg_steps.mean),
            idqn,
            d2,
            metric_id,
            _reduction(_mean_of(idqn, metric_id), _mean_of(d2, metric_id)),
        )
        for metric_id, reading in (
            ("average_steps_to_convergence", "steps to convergence"),
            ("average_episode_length", "episode length"),
        )
    ]
    rows += [
        _claim(
            claims[claim_id].text,
            "reward",
            "value",
            claims[claim_id].value,
            published_row.avg_reward.mean,
            None,
            condition,
            "average_reward",
            _mean_of(condition, "average_reward"),
        )
        for claim_id, condition, published_row in (
            ("reward_from", idqn, p_idqn),
            ("reward_to", d2, p_d2),
        )
    ]
    gain = claims["success_gain"]
    rows.append(
        _claim(
            gain.text,
            "pp",
            "difference",
            gain.value,
            _difference(p_d2.success_rate.mean, p_idqn.success_rate.mean),
            idqn,
            d2,
            "success_rate",
            _difference(_mean_of(d2, "success_rate"), _mean_of(idqn, "success_rate")),
        )
    )
    roman = {"table1": "I", "table2": "II"}[name]
    for metric_id, unit, label, value in (
        ("average_reward", "reward", "Avg Reward", lambda row: row.avg_reward.mean),
        ("success_rate", "pp", "Success rate", lambda row: row.success_rate.mean),
    ):
        for (high, p_high), (low, p_low) in (
            ((d2, p_d2), (shared, p_shared)),
            ((shared, p_shared), (idqn, p_idqn)),
        ):
            rows.append(
                _claim(
                    f"Ordering: {label}, {_label_of(high)} − {_label_of(low)} > 0",
                    unit,
                    "difference",
                    f"Table {roman}'s order",
                    value(p_high) - value(p_low),
                    low,
                    high,
                    metric_id,
                    _difference(_mean_of(high, metric_id), _mean_of(low, metric_id)),
                )
            )
    for baseline in (idqn, shared):
        rows.append(
            _claim(
                f"Faster adaptation: recovery after shift, {_label_of(baseline)} − D²CBRL-DQN > 0",
                "episodes",
                "difference",
                "“adapts faster” (Figs. 3–4)",
                None,
                d2,
                baseline,
                "recovery_after_shift",
                _difference(
                    _mean_of(baseline, "recovery_after_shift"),
                    _mean_of(d2, "recovery_after_shift"),
                ),
            )
        )
    return _claims(name + "_claims", title, rows, f"Paper (from its Table {roman})")


def _label_of(condition: Condition | None) -> str:
    return _DASH if condition is None else algo_label(condition.key.algo)


# ---------------------------------------------------------------------------------------------
# Experiment 2 (Fig. 5) and Experiment 3 (Fig. 6)
# ---------------------------------------------------------------------------------------------


def fig5_table(experiment: ExperimentResults) -> Table:
    """Fig. 5 as numbers: stored cases, reward and success per algorithm × δ⁰, with the
    paper's stored-case averages (125.3 at δ⁰ = 0, 41.3 at δ⁰ = 0.3, D²CBRL-DQN) beside."""

    def paper_values(condition: Condition, metric_id: str) -> tuple[paper.PaperValue | None, str]:
        if metric_id != "stored_cases" or not condition.key.sharing:
            return None, ""
        for (algo, delta_zero), value in paper.FIG5_STORED_CASES.items():
            if condition.key.algo == algo and math.isclose(condition.key.delta_zero, delta_zero):
                return paper.PaperValue(value), ""
        return None, ""

    return _long_table(
        "fig5_table",
        "Fig. 5 — decay rule δ⁰: stored cases, reward and success rate (exp2)",
        experiment.conditions,
        ("stored_cases", "stored_cases_team", "average_reward", "success_rate"),
        paper_values=paper_values,
        notes=(
            "Stored cases per agent: the case base each agent uses (DQN_Sh(CBR): the one shared "
            "base); team: all the cases the team holds (D²CBRL-DQN: the sum of the N bases). "
            "— : runs written before the team count existed.",
            "Paper: only Fig. 5a's stored-case averages of D²CBRL-DQN are printed (§VI-C), "
            "without saying per agent or for the team (shown beside per agent); Fig. 5b has no "
            "numbers in the text.",
        ),
    )


def _without_delta_zero(condition: Condition) -> str:
    data = json.loads(condition.uid)
    del data["cbr"]["delta_zero"]
    return json.dumps(data, sort_keys=True)


def decay_levels_table(
    experiment: ExperimentResults, others: Sequence[ExperimentResults]
) -> Table | None:
    """Experiment 2's δ⁰ levels beside those of the same setting in ``others``: a condition of
    another experiment joins when its config differs from one of ``experiment``'s only in
    ``cbr.delta_zero`` (Experiment 1 without coordinates runs exp2's setting at the paper's
    δ⁰ = 0.1, with the same seeds and so the same layouts). Rows per learner in δ⁰ order; None
    when no other experiment holds such a condition (the table would repeat Fig. 5's)."""
    settings = {_without_delta_zero(c) for c in experiment.conditions}
    levels = [(c, experiment.name) for c in experiment.conditions]
    for other in others:
        if other.name == experiment.name:
            continue
        levels += [
            (c, other.name)
            for c in other.conditions
            if c.key.algo in _CASE_LEARNERS and _without_delta_zero(c) in settings
        ]
    if len(levels) == len(experiment.conditions):
        return None
    levels.sort(key=lambda item: (item[0].key.sort_key(), item[1]))
    conditions = [
        dataclasses.replace(
            c,
            label=f"{algo_label(c.key.algo, c.key.sharing)}, δ⁰={c.key.delta_zero:g} ({name})",
        )
        for c, name in levels
    ]
    return _long_table(
        "fig5_levels",
        "Fig. 5 beside the other δ⁰ of its setting in these results (beyond the paper)",
        conditions,
        (
            "stored_cases",
            "stored_cases_team",
            "success_rate",
            "average_reward",
            "recovery_after_shift",
        ),
        notes=(
            "Each condition's runs as its own experiment reports them (same numbers and CIs); "
            "the experiment in brackets. Experiment 1 without coordinates is Experiment 2's "
            "setting at DESIGN's δ⁰ = 0.1 (the paper's parameter list), with the same seeds "
            "and so the same layouts.",
        ),
    )


#: §VI-C: "activating the decayment rule slightly reduces reward and step performance but
#: significantly lowers the number of stored cases … with minimal performance loss" — said of
#: both learners; each change as (metric, unit, label, the words, claimed sign of on − off).
_FIG5_CHANGES = (
    ("average_reward", "reward", "Avg Reward change", "“slightly reduces”", -1.0),
    (
        "average_episode_length",
        "steps",
        "Avg Steps change (episode length)",
        "“slightly reduces step performance”",
        +1.0,
    ),
    ("success_rate", "pp", "Success rate change", "“minimal performance loss”", -1.0),
)


def fig5_claims(experiment: ExperimentResults) -> Table:
    """§VI-C's claims about the decay rule, per algorithm, from δ⁰ = 0 to each active δ⁰: the
    stored-case reduction (the paper's 3.03× for D²CBRL-DQN, 125.3 → 41.3; "significantly
    lowers" for both) and the small cost in reward, steps and success (:data:`_FIG5_CHANGES`,
    each tested on its claimed side)."""
    stored = paper.FIG5_STORED_CASES
    active = paper.FIG5_DELTA_ZERO_ACTIVE
    rows: list[ClaimRow] = []
    for algo in ("d2cbrl", "dqn_sh_cbr"):
        off = _find(experiment, algo, delta_zero=0.0)
        deltas = {c.key.delta_zero for c in experiment.conditions if c.key.algo == algo}
        for delta_zero in sorted(deltas - {0.0}):
            on = _find(experiment, algo, delta_zero=delta_zero)
            papers = algo == "d2cbrl" and math.isclose(delta_zero, active)
            name = f"{algo_label(algo)}, δ⁰ = 0 → {delta_zero:g}"
            rows.append(
                _claim(
                    f"Stored-case reduction, {name}",
                    "×",
                    "ratio",
                    paper.FIG5_STORED_CASES_REDUCTION if papers else "“significantly lowers”",
                    _ratio(stored[("d2cbrl", 0.0)], stored[("d2cbrl", active)]) if papers else None,
                    off,
                    on,
                    "stored_cases",
                    _ratio(_mean_of(off, "stored_cases"), _mean_of(on, "stored_cases")),
                )
            )
            rows += [
                _claim(
                    f"{label}, {name} {'<' if direction < 0 else '>'} 0",
                    unit,
                    "difference",
                    words,
                    None,
                    off,
                    on,
                    metric_id,
                    _difference(_mean_of(on, metric_id), _mean_of(off, metric_id)),
                    direction,
                )
                for metric_id, unit, label, words, direction in _FIG5_CHANGES
            ]
    return _claims(
        "fig5_claims",
        "Fig. 5 — what the decay rule δ⁰ changes: the paper's claims and ours",
        rows,
        "Paper (from 125.3 and 41.3)",
    )


def _sharing_cells(experiment: ExperimentResults) -> dict[tuple[int, int, bool], Condition]:
    """Fig. 6's cells: D²CBRL-DQN's conditions by (N, G, sharing), the first of any two."""
    cells: dict[tuple[int, int, bool], Condition] = {}
    for c in experiment.conditions:
        if c.key.algo == "d2cbrl":
            cells.setdefault((c.key.n_agents, c.key.grid_size, c.key.sharing), c)
    return cells


def fig6_table(experiment: ExperimentResults) -> Table:
    """Fig. 6 as numbers: reward and success rate (mean ± std over seeds) per N × G, with and
    without case sharing (D²CBRL-DQN runs only). The paper prints no numbers for Fig. 6."""
    cells = _sharing_cells(experiment)
    reward, success = METRICS["average_reward"], METRICS["success_rate"]
    rows: list[tuple[str, ...]] = []
    data: list[tuple[Cell, ...]] = []
    wins = {"average_reward": [0, 0], "success_rate": [0, 0]}  # [sharing better, compared]
    for n, g in sorted({(n, g) for n, g, _ in cells}):
        on, off = cells.get((n, g, True)), cells.get((n, g, False))
        aggs = {
            (m.id, sharing): (None if c is None else aggregate(c, m))
            for m in (reward, success)
            for sharing, c in ((True, on), (False, off))
        }
        for m in (reward, success):
            a, b = aggs[(m.id, True)], aggs[(m.id, False)]
            if a is not None and b is not None:
                wins[m.id][0] += a.mean > b.mean
                wins[m.id][1] += 1
        seeds = " / ".join(_seed_count([aggs[("average_reward", s)]]) for s in (True, False))
        rows.append(
            (
                str(n),
                str(g),
                seeds,
                *(
                    _mean_std(aggs[(m.id, s)], m.digits)
                    for m in (reward, success)
                    for s in (True, False)
                ),
            )
        )
        for m in (reward, success):
            for cell in (on, off):
                if cell is not None:
                    data.append(_data_row(cell, m, aggs[(m.id, cell.key.sharing)]))
    ignored = sum(c.key.algo != "d2cbrl" for c in experiment.conditions)
    notes = [
        "Ours: mean ± sample std over seeds (as the paper's Fig. 6; one seed: its value); IQM "
        "and 95 % CIs in the CSV. The paper prints no numbers for Fig. 6.",
        "Sharing better than no sharing (mean): "
        f"reward in {wins['average_reward'][0]}/{wins['average_reward'][1]} (N, G) cells, "
        f"success rate in {wins['success_rate'][0]}/{wins['success_rate'][1]} "
        "(the paper: “consistent performance gains in both metrics”).",
    ]
    if ignored:
        notes.append(f"{ignored} condition(s) of other algorithms in this folder are left out.")
    return Table(
        name="fig6_table",
        title="Fig. 6 — D²CBRL-DQN with / without case sharing over team size N and grid G (exp3)",
        header=(
            "N",
            "G",
            "Seeds (with / without)",
            "Avg Reward, sharing",
            "Avg Reward, no sharing",
            "Success (%), sharing",
            "Success (%), no sharing",
        ),
        align="rrrllll",
        rows=tuple(rows),
        data_header=CSV_COLUMNS,
        data=tuple(data),
        notes=tuple(notes),
    )


#: A Fig. 6 claim's verdict needs this many (N, G) cells (and values of N or G for a trend).
MIN_CELLS_FOR_VERDICT = 3
_FIG6_ALPHA = 0.05  # one-sided tests of the claims across cells


def _sharing_gains(experiment: ExperimentResults, metric_id: str) -> list[tuple[int, int, float]]:
    """(N, G, gain) per cell of D²CBRL-DQN runs both with and without sharing: the mean over
    the seeds both hold (the same layouts) of sharing − no sharing."""
    cells = _sharing_cells(experiment)
    gains = []
    for n, g in sorted({(n, g) for n, g, _ in cells}):
        on = _per_seed(cells.get((n, g, True)), metric_id)
        off = _per_seed(cells.get((n, g, False)), metric_id)
        seeds = sorted(set(on) & set(off))
        if seeds:
            gains.append((n, g, float(np.mean([on[s] - off[s] for s in seeds]))))
    return gains


def _one_sided_verdict(p_claimed: float, p_opposite: float) -> str:
    if p_claimed < _FIG6_ALPHA:
        return "yes"
    if p_opposite < _FIG6_ALPHA:
        return "no: the opposite holds"
    return "not shown (p ≥ 0.05)"


class _CellClaim(NamedTuple):
    """One row of :func:`fig6_claims`: its text, and its numbers for the CSV."""

    claim: str
    paper_text: str
    ours_text: str
    test_text: str
    holds: str
    unit: str  # "pp", "reward", "cells" or "rho"
    statistic: str  # "mean", "positive" or "spearman_rho"
    ours: float | None
    ci_low: float | None = None
    ci_high: float | None = None
    p_value: float | None = None


def _gain_claims(label: str, unit: str, gains: list[tuple[int, int, float]]) -> list[_CellClaim]:
    """The four claims about one metric's per-cell gains (see :func:`fig6_claims`)."""
    values = np.array([gain for _, _, gain in gains])
    n_cells = len(gains)
    enough = n_cells >= MIN_CELLS_FOR_VERDICT
    too_few = f"n/a (< {MIN_CELLS_FOR_VERDICT} cells)"
    rng = bootstrap_rng(f"fig6:{label}", "")
    low, high = metrics.bootstrap_ci(values, np.mean, rng, BOOTSTRAP_RESAMPLES, vectorized=True)
    # the CI is over cells: claim_verdict's count of seeds does not apply
    mean_holds = claim_verdict(None, low, high, MIN_SEEDS_FOR_VERDICT, 0.0) if enough else too_few
    ci_text = f"[{_claim_text(low, unit)}, {_claim_text(high, unit)}] ({n_cells} cells)"
    sign = metrics.sign_test(values)
    claims = [
        _CellClaim(
            f"{label} gain from sharing, mean over (N, G) cells",
            "“consistent performance gains”",
            _claim_text(float(values.mean()), unit),
            ci_text if n_cells > 1 else _DASH,
            mean_holds,
            unit,
            "mean",
            float(values.mean()),
            low,
            high,
        ),
        _CellClaim(
            f"{label}: cells where sharing is better",
            "“consistent”",
            f"{sign.positive} of {n_cells}",
            f"sign test p = {sign.p_greater:.3g}",
            _one_sided_verdict(sign.p_greater, sign.p_less) if enough else too_few,
            "cells",
            "positive",
            sign.positive,
            p_value=sign.p_greater,
        ),
    ]
    for axis, name in ((0, "N"), (1, "G")):
        xs = np.array([cell[axis] for cell in gains], dtype=float)
        text = f"{label} gain grows with {name}"
        paper_text = "“growing as N and G increase”"
        trend = (
            metrics.rank_trend(xs, values)
            if enough and len(set(xs)) >= MIN_CELLS_FOR_VERDICT
            else None
        )
        if trend is None or math.isnan(trend.rho):
            if not enough:
                why = too_few
            elif trend is None:
                why = f"n/a (< {MIN_CELLS_FOR_VERDICT} values of {name})"
            else:
                why = "n/a (no variation)"
            claims.append(
                _CellClaim(text, paper_text, _DASH, _DASH, why, "rho", "spearman_rho", None)
            )
            continue
        claims.append(
            _CellClaim(
                text,
                paper_text,
                f"ρ = {trend.rho:+.2f}",
                f"Spearman p = {trend.p_increasing:.3g}",
                _one_sided_verdict(trend.p_increasing, trend.p_decreasing),
                "rho",
                "spearman_rho",
                trend.rho,
                p_value=trend.p_increasing,
            )
        )
    return claims


def fig6_claims(experiment: ExperimentResults) -> Table:
    """The claims of the paper's §VI-D about Fig. 6 — "enabling case sharing yields consistent
    performance gains in both metrics, with improvements growing as N and G increase" — tested
    across the (N, G) cells, one gain per cell (:func:`_sharing_gains`): the mean gain with a
    percentile-bootstrap CI over cells, the sign test of the gains (:func:`metrics.sign_test`),
    and their rank trend against N and against G (:func:`metrics.rank_trend`)."""
    claims: list[tuple[_CellClaim, int]] = []
    for metric_id, unit, label in (
        ("success_rate", "pp", "Success rate"),
        ("average_reward", "reward", "Avg Reward"),
    ):
        gains = _sharing_gains(experiment, metric_id)
        if gains:
            claims += [(claim, len(gains)) for claim in _gain_claims(label, unit, gains)]
    return Table(
        name="fig6_claims",
        title="Fig. 6 — what case sharing gains across team sizes and grids: the claims and ours",
        header=("Claim", "Paper (text, §VI-D)", "Ours", "95 % CI / test", "Holds?"),
        align="lllll",
        rows=tuple((c.claim, c.paper_text, c.ours_text, c.test_text, c.holds) for c, _ in claims),
        data_header=(
            *("claim", "unit", "paper_text", "statistic", "ours"),
            *("ci_low", "ci_high", "p_value", "n_cells", "holds"),
        ),
        data=tuple(
            (
                c.claim,
                c.unit,
                c.paper_text,
                c.statistic,
                c.ours,
                c.ci_low,
                c.ci_high,
                c.p_value,
                n_cells,
                c.holds,
            )
            for c, n_cells in claims
        ),
        notes=(
            "A cell: one (N, G) with D²CBRL-DQN runs both with and without sharing; its gain is "
            "the mean over the seeds both hold of sharing − no sharing (they meet the same "
            "layouts). Mean gain: percentile-bootstrap 95 % CI over cells. Cells better: exact "
            "sign test, one-sided. Grows with N (G): Spearman's ρ of the cells' gains against N "
            "(G), one-sided p. Holds?: yes at p < 0.05 (or a CI above zero); a verdict needs "
            f"≥ {MIN_CELLS_FOR_VERDICT} cells, and a trend ≥ {MIN_CELLS_FOR_VERDICT} values of "
            "N or G. The paper prints no numbers for Fig. 6.",
        ),
    )


def summary_table(experiment: ExperimentResults, name: str) -> Table:
    """Every metric per condition, for an experiment that is not one of the paper's."""
    return _long_table(
        name,
        f"Summary of `{experiment.name}`",
        experiment.conditions,
        (*_TABLE_METRICS, "stored_cases", "stored_cases_team"),
    )


def conditions_table(
    experiment: ExperimentResults, name: str, title: str, conditions: Sequence[Condition]
) -> Table:
    """Table I / II's metrics (without the paper's column) for some of an experiment's
    conditions, with mean ± std and IQM [95 % CI]."""
    return _long_table(
        name,
        title,
        conditions,
        _TABLE_METRICS,
        first_column="Algorithm",
        notes=(_unconverged_note(dataclasses.replace(experiment, conditions=tuple(conditions))),),
    )


_SETTING_TEXT: dict[str, Callable[[object], str]] = {
    "global_coords": lambda v: "coords" if v else "no coords",
    "n_agents": lambda v: f"N={v}",
    "env.shift_schedule": lambda v: str(v).replace("_", " "),
}


def _setting_text(field: str, value: object) -> str:
    """``no coords``, ``N=4``, ``target only``; other fields as ``field=value``."""
    text = _SETTING_TEXT.get(field)
    return f"{field}={value}" if text is None else text(value)


def _setting_value(condition: Condition, field: str) -> object:
    """A condition's value of ``field``: a :class:`ConditionKey` field by name, else a dotted
    config field (``env.shift_schedule``)."""
    if field in ConditionKey._fields:
        return getattr(condition.key, field)
    value: object = condition.config
    for part in field.split("."):
        value = getattr(value, part)
    return value


def setting_of(condition: Condition, fields: Sequence[str]) -> str:
    """The setting a condition belongs to, as text (``no coords, N=2``; ``target only``)."""
    return ", ".join(_setting_text(f, _setting_value(condition, f)) for f in fields)


#: The studies with a probability-of-improvement table, and the fields that make a setting:
#: D²CBRL-DQN is compared with each learner of the same setting, then over all settings.
IMPROVEMENT_STUDIES: dict[str, tuple[str, ...]] = {
    "exp-sharing": ("global_coords", "n_agents"),
    "exp-scale": ("n_agents",),
    "exp-shifts": ("env.shift_schedule",),
}


def study_improvement_name(experiment: str) -> str:
    """The table name of :func:`study_improvement_table` for ``experiment`` (``exp_scale_poi``)."""
    return f"{experiment.replace('-', '_')}_poi"


def study_improvement_table(experiment: ExperimentResults) -> Table:
    """:func:`improvement_table` of a study of :data:`IMPROVEMENT_STUDIES`, named by
    :func:`study_improvement_name`, per the study's settings."""
    return improvement_table(
        experiment,
        study_improvement_name(experiment.name),
        "Probability of improvement of D²CBRL-DQN over each learner, per setting",
        within=IMPROVEMENT_STUDIES[experiment.name],
    )


#: The metrics of :func:`improvement_table` (higher is better for both).
IMPROVEMENT_METRICS: tuple[str, ...] = ("success_rate", "average_reward")


def _improvement_cell(
    metric: Metric, pairs: Sequence[tuple[Condition, Condition]]
) -> tuple[str, float | None, float | None, float | None]:
    """P(better > other) on ``metric`` over seeds, averaged over the (better, other) pairs of
    ``pairs`` (one per setting; rliable's average over tasks), as text and as (estimate,
    CI low, high)."""
    tasks = []
    for better, other in pairs:
        x = [v for run in better.runs if (v := metric.per_run(run)) is not None]
        y = [v for run in other.runs if (v := metric.per_run(run)) is not None]
        if not x or not y:
            return _DASH, None, None, None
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
    within: Sequence[str] = ("global_coords", "n_agents"),
) -> Table:
    """The probability of improvement of ``algo`` (with sharing) over each other condition
    with the same ``within`` key fields (rliable's P(X > Y) over seeds, with a 95 %
    percentile-bootstrap CI), on :data:`IMPROVEMENT_METRICS`; where there are several
    settings, also over all of them per other learner (rliable's average probability of
    improvement over tasks, the bootstrap stratified by setting)."""
    groups: dict[tuple[object, ...], list[Condition]] = {}
    for condition in experiment.conditions:
        groups.setdefault(tuple(_setting_value(condition, f) for f in within), []).append(condition)
    header = ["Setting", f"{algo_label(algo)} vs.", "Seeds"]
    header += [f"P(better): {METRICS[m].label}" for m in IMPROVEMENT_METRICS]
    rows: list[tuple[str, ...]] = []
    data: list[tuple[Cell, ...]] = []
    starts: list[int] = []
    # versus label → the (ours, theirs) pair of every setting, for the average over settings
    across: dict[str, list[tuple[Condition, Condition]]] = {}
    settings = 0
    for key, conditions in groups.items():
        mine = [c for c in conditions if c.key.algo == algo and c.key.sharing]
        if len(mine) != 1:
            continue
        settings += 1
        setting = ", ".join(_setting_text(f, v) for f, v in zip(within, key, strict=True))
        starts.append(len(rows))
        for other in conditions:
            if other is mine[0]:
                continue
            versus = algo_label(other.key.algo, other.key.sharing)
            across.setdefault(versus, []).append((mine[0], other))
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
        aggs = [aggregate(condition, m) for m in columns]
        rows.append(
            (
                condition.label,
                _seed_count(aggs),
                _shift_count(condition),
                *(_mean_std(agg, m.digits) for agg, m in zip(aggs, columns, strict=True)),
            )
        )
        data += [_data_row(condition, m, agg) for agg, m in zip(aggs, columns, strict=True)]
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


_CASE_LEARNERS = ("dqn_sh_cbr", "d2cbrl")  # the learners with a case memory


def _bin_label(first: int, last: int | None) -> str:
    if last is None:
        return f"{first}+"
    return str(first) if first == last else f"{first}–{last}"


def stale_case_table(experiment: ExperimentResults, name: str, title: str) -> Table:
    """How long stale cases last after a shift (beyond the paper): per condition with a case
    memory, the collisions on a case's action per agent-episode by episode after each shift
    (:func:`d2cbrl.metrics.by_episode_after_shift` over :data:`~d2cbrl.metrics.POST_SHIFT_BINS`),
    mean ± sample std over seeds of the per-run value. Runs written before ``case_collisions``
    existed are left out."""
    bins = metrics.POST_SHIFT_BINS
    rows: list[tuple[str, ...]] = []
    data: list[tuple[Cell, ...]] = []
    for condition in experiment.conditions:
        if condition.config.algo not in _CASE_LEARNERS:
            continue
        per_run = [
            metrics.by_episode_after_shift(run.table, "case_collisions", bins)
            for run in condition.runs
            if run.table.has("case_collisions")
        ]
        if not per_run:
            continue
        values = np.array(per_run)  # (seeds, bins)
        cells = []
        for k in range(len(bins)):
            column = values[:, k][np.isfinite(values[:, k])]
            if column.size == 0:
                cells.append(_DASH)
                continue
            mean, std = metrics.mean_std(column)
            cells.append(f"{_num(mean, 1)} ± {_num(std, 1)}" if column.size > 1 else _num(mean, 1))
            data.append((condition.label, _bin_label(*bins[k]), int(column.size), mean, std))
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
            "Collisions on steps whose action came from a case, per agent and episode, by "
            "episode after each shift (1 = the first episode on the new layout; every layout "
            "after the first, every agent); per run the mean over those episodes, then mean ± "
            "sample std over seeds. How long stale cases keep steering agents into new "
            "obstacles. Not in the paper; learners without cases are not shown.",
        ),
    )


# ---------------------------------------------------------------------------------------------
# The README's Experiment-1 table
# ---------------------------------------------------------------------------------------------


def _short(agg: metrics.SeedAggregate | None) -> str:
    if agg is None:
        return _DASH
    if agg.n == 1:  # no spread from one seed
        return f"{_num(agg.mean, 1)} (1 seed)"
    return f"{_num(agg.mean, 1)} ± {_num(agg.std, 1)}"


def readme_exp1_table(
    coords: ExperimentResults | None, nocoords: ExperimentResults | None
) -> Table:
    """Experiment 1 as the README shows it: per algorithm, success % and average reward
    (mean ± sample std over seeds) with and without coordinates, the paper's beside each."""
    settings = ((coords, paper.TABLE_I), (nocoords, paper.TABLE_II))
    success, reward = METRICS["success_rate"], METRICS["average_reward"]
    rows = []
    for algo, label in ALGO_LABELS.items():
        if algo not in paper.TABLE_I:
            continue  # the sharing baselines beyond the paper are not in Experiment 1
        row = [label]
        for experiment, published in settings:
            condition = None if experiment is None else _find(experiment, algo)
            row += [
                _short(None if condition is None else aggregate(condition, m))
                for m in (success, reward)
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


# ---------------------------------------------------------------------------------------------
# The README's tables of the studies beyond the paper
# ---------------------------------------------------------------------------------------------

#: The columns of every study's README table, then each study's own.
STUDY_README_METRICS: tuple[str, ...] = (
    "success_rate",
    "average_reward",
    "recovery_after_shift",
    "success_auc20_after_shift",
)
STUDY_README_EXTRA: dict[str, tuple[str, ...]] = {
    "exp-comm": ("sent_kib_bound",),
    "exp-memory": ("stored_kib", "stored_kib_team"),
}


def readme_study_table(experiment: ExperimentResults) -> Table:
    """A study as the README shows it: one row per condition, its seeds, and mean ± sample std
    over seeds of :data:`STUDY_README_METRICS` (and the study's own columns); one seed's value
    alone."""
    metric_ids = STUDY_README_METRICS + STUDY_README_EXTRA.get(experiment.name, ())
    rows = []
    for condition in experiment.conditions:
        aggs = [aggregate(condition, METRICS[m]) for m in metric_ids]
        rows.append((condition.label, _seed_count(aggs), *(_mean_std(a, 1) for a in aggs)))
    return Table(
        name=f"readme_{experiment.name}",
        title=f"{experiment.name} (README)",
        header=("condition", "seeds", *(METRICS[m].label for m in metric_ids)),
        align="lr" + "r" * len(metric_ids),
        rows=tuple(rows),
        data_header=(),
        data=(),
    )
