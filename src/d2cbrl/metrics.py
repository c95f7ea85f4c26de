"""The paper's metrics, computed from the episode table (paper §VI-A; docs/design.md#metrics).

The episode table (its schema, validation and file format) is :mod:`d2cbrl.episodes`. This
module turns a table into the numbers of the paper's Tables I/II and figures, and aggregates
them over seeds:

===============================  ===========================================================
metric                           definition (per run)
===============================  ===========================================================
:func:`average_reward`           mean episode return over all (agent, episode) rows
:func:`success_rate`             fraction of (agent, episode) rows that reached the target
:func:`steps_to_convergence`     per (agent, layout): env steps before the first run of W good
                                 episodes (success and length ≤ 2 × shortest path)
:func:`recovery_after_shift`     per (agent, layout ≥ 1): episodes from the shift until the
                                 rolling success rate over W episodes first reaches 0.8
:func:`adaptation_after_shift`   per (agent, layout ≥ 1): that recovery, the zero-shot success
                                 (first episode of the layout) and the AUC20 (mean success over
                                 its first 20 episodes)
:func:`post_shift_anatomy`       per (agent, layout ≥ 1), over the first 10 episodes of the
                                 layout: failure rate, collisions and the case-action ones,
                                 episode length
:func:`stored_cases`             mean case-base size over all rows (per agent)
:func:`stored_cases_team`        mean number of cases the whole team holds, over episodes
===============================  ===========================================================

Over seeds: :func:`mean_std` (the paper's "±"), :func:`iqm` and :func:`bootstrap_ci`
(rliable's interquartile mean, ``scipy.stats.trim_mean``, with a percentile-bootstrap
confidence interval, ``scipy.stats.bootstrap``); between two conditions,
:func:`probability_of_improvement` P(X > Y) with :func:`probability_of_improvement_ci`
(rliable's, Agarwal et al. 2021). Across settings (Fig. 6's (N, G) cells): :func:`sign_test`
(are the gains more often positive?) and :func:`rank_trend` (do they grow with N or G?
Spearman's ρ).

Every metric takes a table as rows, as columns or as validated :class:`~d2cbrl.episodes.Episodes`;
it is validated once (:func:`~d2cbrl.episodes.check_table`), and :func:`summarize` hands the
validated table to each metric, so nothing is checked twice.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterator, Sequence
from typing import Any, NamedTuple, TypeAlias

import numpy as np
import numpy.typing as npt
from scipy import stats

from d2cbrl.episodes import Episodes, EpisodeTable, check_table

__all__ = [
    "AUC_EPISODES",
    "POST_SHIFT_BINS",
    "POST_SHIFT_EPISODES",
    "RECOVERY_THRESHOLD",
    "RECOVERY_WINDOW",
    "Adaptation",
    "AdaptationSummary",
    "Convergence",
    "ConvergenceSummary",
    "PostShift",
    "PostShiftSummary",
    "Recovery",
    "RecoverySummary",
    "SeedAggregate",
    "ShiftMeans",
    "SignTest",
    "Trend",
    "adaptation_after_shift",
    "aggregate_over_seeds",
    "average_adaptation_after_shift",
    "average_episode_length",
    "average_post_shift_anatomy",
    "average_probability_of_improvement",
    "average_probability_of_improvement_ci",
    "average_recovery_after_shift",
    "average_reward",
    "average_steps_to_convergence",
    "bootstrap_ci",
    "by_episode_after_shift",
    "iqm",
    "mean_std",
    "paired_bootstrap_ci",
    "per_agent_average_reward",
    "per_agent_success_rate",
    "post_shift_anatomy",
    "probability_of_improvement",
    "probability_of_improvement_ci",
    "rank_trend",
    "recovery_after_shift",
    "shift_means",
    "sign_test",
    "steps_to_convergence",
    "stored_cases",
    "stored_cases_team",
    "success_rate",
    "summarize",
    "total_steps",
    "trim_mean",
]

Table: TypeAlias = EpisodeTable | Episodes
IntArray: TypeAlias = npt.NDArray[np.int64]
FloatArray: TypeAlias = npt.NDArray[np.float64]
BoolArray: TypeAlias = npt.NDArray[np.bool_]


def _agent_layout_groups(a: Episodes) -> Iterator[tuple[int, int, IntArray]]:
    """Yield (agent, layout, row indices in episode order) for each (agent, layout) pair.

    Pairs come sorted by agent, then layout index.
    """
    order = np.lexsort((a["episode"], a["layout"], a["agent"]))  # sort by agent, layout, episode
    agent, layout = a["agent"][order], a["layout"][order]
    starts = np.flatnonzero(
        np.concatenate(([True], (agent[1:] != agent[:-1]) | (layout[1:] != layout[:-1])))
    )
    ends = np.append(starts[1:], order.size)
    for start, end in zip(starts, ends, strict=True):
        yield int(agent[start]), int(layout[start]), order[start:end]


# ---------------------------------------------------------------------------------------------
# Argument checks
# ---------------------------------------------------------------------------------------------


def _check_window(window: int, name: str = "window") -> None:
    if isinstance(window, bool) or not isinstance(window, numbers.Integral) or window < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {window!r}")


def _check_real(value: float, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return float(value)


def _check_threshold(threshold: float, name: str = "threshold") -> None:
    if not 0.0 < _check_real(threshold, name) <= 1.0:
        raise ValueError(f"{name} must be in (0, 1], got {threshold!r}")


def _check_length_factor(length_factor: float) -> None:
    if _check_real(length_factor, "length_factor") <= 0.0:
        raise ValueError(f"length_factor must be > 0, got {length_factor!r}")


# ---------------------------------------------------------------------------------------------
# Per-run metrics
# ---------------------------------------------------------------------------------------------


def average_reward(table: Table) -> float:
    """Average Reward (paper §VI-A (i)): mean of ``return`` over all (agent, episode) rows."""
    return float(np.mean(check_table(table)["return"]))


def success_rate(table: Table) -> float:
    """Average Success Rate (paper §VI-A (iii)): fraction of (agent, episode) rows with success."""
    return float(np.mean(check_table(table)["success"]))


def stored_cases(table: Table) -> float:
    """Stored cases per agent (paper Fig. 5): mean ``case_base_size`` over all (agent, episode)
    rows — the size of the case base the agent uses at episode end, so with ``dqn_sh_cbr``
    every agent reports the one shared base."""
    return float(np.mean(check_table(table)["case_base_size"]))


def stored_cases_team(table: Table) -> float | None:
    """Stored cases of the team: mean over episodes of ``team_case_base_size`` (the one shared
    base of ``dqn_sh_cbr``, the sum of the N bases of ``d2cbrl``); None for a table written
    before that column existed."""
    a = check_table(table)
    return float(np.mean(a["team_case_base_size"])) if a.has("team_case_base_size") else None


def average_episode_length(table: Table) -> float:
    """Mean ``length`` (steps an agent was active) over all (agent, episode) rows."""
    return float(np.mean(check_table(table)["length"]))


def total_steps(table: Table) -> int:
    """Environment steps of the run: per episode the longest agent ``length``, summed."""
    a = check_table(table)
    episodes, episode_index = np.unique(a["episode"], return_inverse=True)
    longest = np.zeros(episodes.size, dtype=np.int64)  # (n_episodes,)
    np.maximum.at(longest, episode_index, a["length"])
    return int(longest.sum())


def _per_agent_mean(a: Episodes, column: str) -> FloatArray:
    """Mean of ``column`` per agent, agents in ascending index order."""
    agents, agent_index = np.unique(a["agent"], return_inverse=True)
    sums = np.bincount(agent_index, weights=a[column].astype(np.float64), minlength=agents.size)
    return sums / np.bincount(agent_index, minlength=agents.size)


def per_agent_average_reward(table: Table) -> FloatArray:
    """Mean ``return`` over episodes for each agent, in ascending agent index order."""
    return _per_agent_mean(check_table(table), "return")


def per_agent_success_rate(table: Table) -> FloatArray:
    """Fraction of successful episodes for each agent, in ascending agent index order."""
    return _per_agent_mean(check_table(table), "success")


class Convergence(NamedTuple):
    """Steps to convergence per (agent, layout) pair, sorted by agent then layout."""

    agent: IntArray  # (n_pairs,)
    layout: IntArray  # (n_pairs,)
    steps: IntArray  # (n_pairs,) the agent's env steps in the layout before convergence
    converged: BoolArray  # (n_pairs,) False: never converged, ``steps`` = all its steps there


class ConvergenceSummary(NamedTuple):
    """Average Steps to Convergence and how many (agent, layout) pairs never converged."""

    mean: float
    unconverged: int


def _first_stable_run(good: BoolArray, window: int) -> int | None:
    """Index of the first episode that starts ``window`` consecutive good episodes, or None.

    A run that would extend past the last episode does not count.
    """
    if good.size < window:
        return None
    done = np.concatenate(([0], np.cumsum(good)))  # done[i] = good episodes among the first i
    full = (done[window:] - done[:-window]) == window  # (n - window + 1,) run starting at i
    hits = np.flatnonzero(full)
    return int(hits[0]) if hits.size else None


def steps_to_convergence(table: Table, window: int = 10, length_factor: float = 2.0) -> Convergence:
    """Steps to convergence (paper §VI-A (ii), made precise in docs/design.md#convergence), per
    (agent, layout).

    An episode is *good* when it succeeded and ``length ≤ length_factor × shortest_path``.
    Within each layout, for each agent (its episodes in order), the layout converged at the
    first episode that starts ``window`` consecutive good episodes, all inside the layout;
    ``steps`` is the sum of the agent's ``length`` over the layout's episodes before that
    one (0 when the run starts at the layout's first episode). A pair that never converges
    gets ``steps`` = all the agent's steps in the layout and ``converged`` = False.
    """
    _check_window(window)
    _check_length_factor(length_factor)
    a = check_table(table)
    good = (a["success"] == 1) & (a["length"] <= length_factor * a["shortest_path"])
    agents: list[int] = []
    layouts: list[int] = []
    steps: list[int] = []
    converged: list[bool] = []
    for agent, layout, rows in _agent_layout_groups(a):
        start = _first_stable_run(good[rows], window)
        lengths = a["length"][rows]
        agents.append(agent)
        layouts.append(layout)
        steps.append(int(lengths.sum() if start is None else lengths[:start].sum()))
        converged.append(start is not None)
    return Convergence(
        agent=np.array(agents, dtype=np.int64),
        layout=np.array(layouts, dtype=np.int64),
        steps=np.array(steps, dtype=np.int64),
        converged=np.array(converged, dtype=np.bool_),
    )


def average_steps_to_convergence(
    table: Table, window: int = 10, length_factor: float = 2.0
) -> ConvergenceSummary:
    """Average Steps to Convergence: mean of :func:`steps_to_convergence` over all (agent,
    layout) pairs (unconverged pairs count all their steps), and the unconverged count."""
    result = steps_to_convergence(table, window=window, length_factor=length_factor)
    return ConvergenceSummary(
        mean=float(np.mean(result.steps)), unconverged=int(np.sum(~result.converged))
    )


#: The recovery rule (docs/design.md#recovery): the rolling success rate over this many episodes …
RECOVERY_WINDOW = 10
#: … first reaches this.
RECOVERY_THRESHOLD = 0.8


class Recovery(NamedTuple):
    """Recovery after a shift per (agent, layout ≥ 1) pair, sorted by agent then layout."""

    agent: IntArray  # (n_pairs,)
    layout: IntArray  # (n_pairs,)
    episodes: IntArray  # (n_pairs,) episodes since the shift, the recovering one included
    censored: BoolArray  # (n_pairs,) True: never recovered, ``episodes`` = the layout's length


class RecoverySummary(NamedTuple):
    """Mean recovery after a shift (None without a shift) and the number of censored pairs."""

    mean: float | None
    censored: int


def _episodes_to_recover(success: IntArray, window: int, threshold: float) -> int | None:
    """Episodes until the success rate over the last ``window`` first reaches ``threshold``.

    Only full windows count, so the earliest value is ``window``; None if never.
    """
    if success.size < window:
        return None
    done = np.concatenate(([0], np.cumsum(success)))
    rate = (done[window:] - done[:-window]) / window  # rate[j]: episodes j .. j + window - 1
    hits = np.flatnonzero(rate >= threshold)
    return int(hits[0]) + window if hits.size else None


def recovery_after_shift(
    table: Table, window: int = RECOVERY_WINDOW, threshold: float = RECOVERY_THRESHOLD
) -> Recovery:
    """Recovery after a shift (docs/design.md#recovery), per agent and layout k ≥ 1.

    Layout k ≥ 1 starts with a distributional shift. Over the agent's episodes of that
    layout, in order, the rolling success rate is the mean ``success`` of the last
    ``window`` episodes of the layout (full windows only). ``episodes`` is m, the number of
    episodes since the shift (the first episode of the layout is 1) at which that rate first
    reaches ``threshold``; the earliest possible m is ``window``. A pair that never recovers
    is censored at the layout's length in episodes. Layout 0 (no shift before it) is left out.
    """
    _check_window(window)
    _check_threshold(threshold)
    a = check_table(table)
    agents: list[int] = []
    layouts: list[int] = []
    episodes: list[int] = []
    censored: list[bool] = []
    for agent, layout, rows in _agent_layout_groups(a):
        if layout < 1:
            continue
        m = _episodes_to_recover(a["success"][rows], window, threshold)
        agents.append(agent)
        layouts.append(layout)
        episodes.append(rows.size if m is None else m)
        censored.append(m is None)
    return Recovery(
        agent=np.array(agents, dtype=np.int64),
        layout=np.array(layouts, dtype=np.int64),
        episodes=np.array(episodes, dtype=np.int64),
        censored=np.array(censored, dtype=np.bool_),
    )


def average_recovery_after_shift(
    table: Table, window: int = RECOVERY_WINDOW, threshold: float = RECOVERY_THRESHOLD
) -> RecoverySummary:
    """Mean of :func:`recovery_after_shift` over (agent, layout ≥ 1) pairs, censored values
    included at the layout's length; None when the table holds no shift."""
    result = recovery_after_shift(table, window=window, threshold=threshold)
    mean = float(np.mean(result.episodes)) if result.episodes.size else None
    return RecoverySummary(mean=mean, censored=int(np.sum(result.censored)))


# ---------------------------------------------------------------------------------------------
# Adaptation per shift (docs/design.md#adaptation): beyond the paper
# ---------------------------------------------------------------------------------------------

#: Episodes of a layout over which :func:`adaptation_after_shift` averages success (AUC20).
AUC_EPISODES = 20
#: Episodes of a layout that :func:`post_shift_anatomy` looks at.
POST_SHIFT_EPISODES = 10


class Adaptation(NamedTuple):
    """Adaptation to each shift per (agent, layout ≥ 1) pair, sorted by agent then layout.

    ``layout`` k is the k-th shift (layout 0 has none before it).
    """

    agent: IntArray  # (n_pairs,)
    layout: IntArray  # (n_pairs,) = the shift's index
    recovery: IntArray  # (n_pairs,) :func:`recovery_after_shift`'s episodes
    censored: BoolArray  # (n_pairs,) True: never recovered, ``recovery`` = the layout's length
    zero_shot: IntArray  # (n_pairs,) success (0/1) in the layout's first episode
    auc20: FloatArray  # (n_pairs,) mean success over the layout's first AUC_EPISODES episodes


def adaptation_after_shift(
    table: Table, window: int = RECOVERY_WINDOW, threshold: float = RECOVERY_THRESHOLD
) -> Adaptation:
    """Adaptation to each shift, per agent and layout k ≥ 1 (the agent's episodes in order).

    - ``recovery``, ``censored``: :func:`recovery_after_shift` with ``window`` and ``threshold``
      (episodes until the rolling success rate reaches it; censored at the layout's length).
    - ``zero_shot``: ``success`` of the layout's first episode — what the agent carried over
      from before the shift, before it learnt anything in the new layout.
    - ``auc20``: the area under the success curve over the layout's first
      :data:`AUC_EPISODES` episodes, normalised to [0, 1] (their mean ``success``); over all the
      layout's episodes when it has fewer.
    """
    a = check_table(table)
    recovery = recovery_after_shift(a, window=window, threshold=threshold)
    zero_shot: list[int] = []
    auc20: list[float] = []
    for _, layout, rows in _agent_layout_groups(a):  # the same pairs, in the same order
        if layout < 1:
            continue
        success = a["success"][rows]
        zero_shot.append(int(success[0]))
        auc20.append(float(np.mean(success[:AUC_EPISODES])))
    return Adaptation(
        agent=recovery.agent,
        layout=recovery.layout,
        recovery=recovery.episodes,
        censored=recovery.censored,
        zero_shot=np.array(zero_shot, dtype=np.int64),
        auc20=np.array(auc20, dtype=np.float64),
    )


class ShiftMeans(NamedTuple):
    """Team means per shift: each metric's mean over the agents, one entry per layout ≥ 1."""

    layout: IntArray  # (n_shifts,) ascending
    recovery: FloatArray  # (n_shifts,)
    zero_shot: FloatArray  # (n_shifts,)
    auc20: FloatArray  # (n_shifts,)


def shift_means(adaptation: Adaptation) -> ShiftMeans:
    """The team's adaptation to each shift: :class:`Adaptation`'s values averaged over agents
    per layout (censored recoveries at the layout's length, as in the run-level mean)."""
    layouts, index = np.unique(adaptation.layout, return_inverse=True)
    counts = np.bincount(index, minlength=layouts.size)

    def mean(values: npt.NDArray[Any]) -> FloatArray:
        sums = np.bincount(index, weights=values.astype(np.float64), minlength=layouts.size)
        return sums / counts

    return ShiftMeans(
        layout=layouts.astype(np.int64),
        recovery=mean(adaptation.recovery),
        zero_shot=mean(adaptation.zero_shot),
        auc20=mean(adaptation.auc20),
    )


class AdaptationSummary(NamedTuple):
    """Run-level means over (agent, layout ≥ 1) pairs; None when the run has no shift."""

    recovery: float | None
    zero_shot: float | None
    auc20: float | None


def average_adaptation_after_shift(
    table: Table, window: int = RECOVERY_WINDOW, threshold: float = RECOVERY_THRESHOLD
) -> AdaptationSummary:
    """Means of :func:`adaptation_after_shift` over all (agent, layout ≥ 1) pairs (censored
    recoveries at the layout's length); all None when the table holds no shift."""
    result = adaptation_after_shift(table, window=window, threshold=threshold)
    if not result.agent.size:
        return AdaptationSummary(None, None, None)
    return AdaptationSummary(
        recovery=float(np.mean(result.recovery)),
        zero_shot=float(np.mean(result.zero_shot)),
        auc20=float(np.mean(result.auc20)),
    )


class PostShift(NamedTuple):
    """The first :data:`POST_SHIFT_EPISODES` episodes of each layout ≥ 1, per (agent, layout)
    pair, sorted by agent then layout: why returns dip after a shift (docs/design.md#collisions)."""

    agent: IntArray  # (n_pairs,)
    layout: IntArray  # (n_pairs,)
    episodes: IntArray  # (n_pairs,) episodes looked at: POST_SHIFT_EPISODES, or the layout's
    failure_rate: FloatArray  # (n_pairs,) fraction of them without success
    collisions: FloatArray  # (n_pairs,) mean collisions per episode
    case_collisions: FloatArray  # (n_pairs,) mean per episode of those from a case's action;
    # NaN for a table without ``case_collisions`` (written before the column existed)
    length: FloatArray  # (n_pairs,) mean episode length (steps the agent was active)


def post_shift_anatomy(table: Table) -> PostShift:
    """Per agent and layout k ≥ 1, over the layout's first :data:`POST_SHIFT_EPISODES`
    episodes (all of them when it has fewer): the failure rate (episodes that did not reach
    the target — the table has no horizon, so an unsuccessful episode stands for one that ran
    out of steps), mean ``collisions``, mean ``case_collisions`` and mean ``length``."""
    a = check_table(table)
    has_case = a.has("case_collisions")
    columns: dict[str, list[float]] = {
        "failure_rate": [],
        "collisions": [],
        "case_collisions": [],
        "length": [],
    }
    agents: list[int] = []
    layouts: list[int] = []
    episodes: list[int] = []
    for agent, layout, rows in _agent_layout_groups(a):
        if layout < 1:
            continue
        first = rows[:POST_SHIFT_EPISODES]
        agents.append(agent)
        layouts.append(layout)
        episodes.append(first.size)
        columns["failure_rate"].append(float(np.mean(1 - a["success"][first])))
        columns["collisions"].append(float(np.mean(a["collisions"][first])))
        columns["case_collisions"].append(
            float(np.mean(a["case_collisions"][first])) if has_case else math.nan
        )
        columns["length"].append(float(np.mean(a["length"][first])))
    return PostShift(
        agent=np.array(agents, dtype=np.int64),
        layout=np.array(layouts, dtype=np.int64),
        episodes=np.array(episodes, dtype=np.int64),
        **{name: np.array(values, dtype=np.float64) for name, values in columns.items()},
    )


#: Episodes after a shift, 1-based and inclusive, in the bins of :func:`by_episode_after_shift`
#: (the last bin runs to the layout's end).
POST_SHIFT_BINS: tuple[tuple[int, int | None], ...] = (
    (1, 1),
    (2, 3),
    (4, 6),
    (7, 11),
    (12, 21),
    (22, 51),
    (52, None),
)


def by_episode_after_shift(
    table: Table, column: str, bins: Sequence[tuple[int, int | None]] = POST_SHIFT_BINS
) -> npt.NDArray[np.float64]:
    """Mean of ``column`` over the episodes of every agent and layout k ≥ 1 whose place in their
    layout (1 = the first episode after the shift) falls in each bin ``(first, last)``
    (``last`` None: to the layout's end); one value per bin, NaN for a bin without episodes
    (and for every bin without a shift). Shows how long a post-shift effect lasts, e.g. the
    collisions on a stale case's action (``case_collisions``)."""
    a = check_table(table)
    if column not in a:
        raise ValueError(f"the episode table has no column {column!r}")
    sums = np.zeros(len(bins))
    counts = np.zeros(len(bins))
    values = a[column].astype(np.float64)
    for _, layout, rows in _agent_layout_groups(a):
        if layout < 1:
            continue
        place = np.arange(1, rows.size + 1)
        for k, (first, last) in enumerate(bins):
            inside = (place >= first) & (place <= (rows.size if last is None else last))
            sums[k] += values[rows[inside]].sum()
            counts[k] += int(inside.sum())
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)


class PostShiftSummary(NamedTuple):
    """Run-level post-shift anatomy; None without a shift (``case_collision_share`` also None
    without the ``case_collisions`` column or without a post-shift collision)."""

    failure_rate: float | None
    collisions: float | None
    case_collision_share: float | None
    length: float | None


def average_post_shift_anatomy(table: Table) -> PostShiftSummary:
    """:func:`post_shift_anatomy` over the run: failure rate, collisions per episode and length
    are means over the (agent, layout ≥ 1) pairs; the case share is the mean case collisions
    per episode over the mean collisions per episode — the share of all post-shift collisions
    that came from a case's action (each collision counts once; a pair without collisions has
    no share of its own, so pair shares are not averaged)."""
    result = post_shift_anatomy(table)
    if not result.agent.size:
        return PostShiftSummary(None, None, None, None)
    collisions = float(np.mean(result.collisions))
    from_cases = float(np.mean(result.case_collisions))  # NaN without the column
    share = from_cases / collisions if collisions > 0 and math.isfinite(from_cases) else None
    return PostShiftSummary(
        failure_rate=float(np.mean(result.failure_rate)),
        collisions=collisions,
        case_collision_share=share,
        length=float(np.mean(result.length)),
    )


def summarize(
    table: Table,
    *,
    convergence_window: int = 10,
    length_factor: float = 2.0,
    recovery_window: int = RECOVERY_WINDOW,
    recovery_threshold: float = RECOVERY_THRESHOLD,
) -> dict[str, Any]:
    """All per-run metrics as a JSON-ready dict (plain float/int/None/list; for summary.json).

    Keys: ``average_reward``, ``success_rate``, ``average_steps_to_convergence``,
    ``unconverged_layouts`` ((agent, layout) pairs), ``recovery_after_shift`` (None without
    a shift), ``censored_recoveries``, ``stored_cases`` (per agent), ``stored_cases_team``
    (None for a table without ``team_case_base_size``), ``n_episodes``, ``n_agents``,
    ``total_steps``, and per agent (ascending index) ``per_agent_average_reward`` and
    ``per_agent_success_rate``.

    Adaptation per shift (None without a shift): ``zero_shot_success_after_shift`` and
    ``success_auc20_after_shift`` (:func:`average_adaptation_after_shift`; the recovery is
    ``recovery_after_shift``), and over the first :data:`POST_SHIFT_EPISODES` episodes after
    each shift ``post_shift_failure_rate``, ``post_shift_collisions`` (per episode),
    ``post_shift_case_collision_share`` (also None for a table without ``case_collisions``
    or without a post-shift collision) and ``post_shift_length``
    (:func:`average_post_shift_anatomy`).
    """
    _check_window(convergence_window, "convergence_window")
    _check_length_factor(length_factor)
    _check_window(recovery_window, "recovery_window")
    _check_threshold(recovery_threshold, "recovery_threshold")
    a = check_table(table)
    convergence = average_steps_to_convergence(a, convergence_window, length_factor)
    recovery = average_recovery_after_shift(a, recovery_window, recovery_threshold)
    adaptation = average_adaptation_after_shift(a, recovery_window, recovery_threshold)
    post_shift = average_post_shift_anatomy(a)
    return {
        "average_reward": average_reward(a),
        "success_rate": success_rate(a),
        "average_steps_to_convergence": convergence.mean,
        "unconverged_layouts": convergence.unconverged,
        "recovery_after_shift": recovery.mean,
        "censored_recoveries": recovery.censored,
        "stored_cases": stored_cases(a),
        "stored_cases_team": stored_cases_team(a),
        "n_episodes": int(np.unique(a["episode"]).size),
        "n_agents": int(np.unique(a["agent"]).size),
        "total_steps": total_steps(a),
        "per_agent_average_reward": [float(v) for v in _per_agent_mean(a, "return")],
        "per_agent_success_rate": [float(v) for v in _per_agent_mean(a, "success")],
        "zero_shot_success_after_shift": adaptation.zero_shot,
        "success_auc20_after_shift": adaptation.auc20,
        "post_shift_failure_rate": post_shift.failure_rate,
        "post_shift_collisions": post_shift.collisions,
        "post_shift_case_collision_share": post_shift.case_collision_share,
        "post_shift_length": post_shift.length,
    }


# ---------------------------------------------------------------------------------------------
# Aggregation over seeds
# ---------------------------------------------------------------------------------------------


def _as_values(values: npt.ArrayLike, name: str = "values") -> FloatArray:
    """A non-empty, finite 1-D float64 vector, or ValueError naming ``name``."""
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be real numbers: {exc}") from exc
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def mean_std(values: npt.ArrayLike) -> tuple[float, float]:
    """Mean and *sample* standard deviation (ddof = 1) over seeds: the paper's "mean ± std".

    Tables I/II do not say which std they report; the sample std is the usual choice for
    five seeds. With a single value the std is 0.0.
    """
    arr = _as_values(values)
    std = float(np.std(arr, ddof=1)) if arr.size > 1 else 0.0
    return float(np.mean(arr)), std


def trim_mean(values: npt.ArrayLike, proportion_to_cut: float) -> float:
    """``scipy.stats.trim_mean``: sort, drop ``int(proportion_to_cut × n)`` values from each
    end, average the rest."""
    arr = _as_values(values)
    p = _check_real(proportion_to_cut, "proportion_to_cut")
    if not 0.0 <= p < 0.5:
        raise ValueError(f"proportion_to_cut must be in [0, 0.5), got {proportion_to_cut!r}")
    return float(stats.trim_mean(arr, p))


def iqm(values: npt.ArrayLike) -> float:
    """Interquartile mean as in rliable: ``trim_mean(values, 0.25)`` (middle 50 %)."""
    return trim_mean(values, 0.25)


def _iqm_along(resamples: FloatArray, axis: int = -1) -> FloatArray:
    """:func:`iqm` of every resample at once (the bootstrap's vectorised statistic: one
    ``scipy.stats.trim_mean`` call instead of one per resample, the same numbers)."""
    return np.asarray(stats.trim_mean(resamples, 0.25, axis=axis))


def bootstrap_ci(
    values: npt.ArrayLike,
    statistic: Callable[..., float | FloatArray],
    rng: np.random.Generator,
    n_resamples: int = 2000,
    confidence: float = 0.95,
    vectorized: bool = False,
) -> tuple[float, float]:
    """Percentile-bootstrap confidence interval of ``statistic`` over ``values``.

    ``vectorized``: ``statistic(resamples, axis=-1)`` computes every resample's value at once
    (scipy's ``vectorized=True``; same resamples, same numbers, far faster).

    ``scipy.stats.bootstrap(method="percentile")``: ``n_resamples`` resamples of len(values)
    with replacement drawn from ``rng``, and the (1 − confidence)/2 and (1 + confidence)/2
    quantiles (linear interpolation) of the statistic over them.
    """
    arr = _as_values(values)
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    _check_window(n_resamples, "n_resamples")
    if not 0.0 < _check_real(confidence, "confidence") < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if arr.size == 1:  # every resample is the one value (scipy refuses a single sample)
        value = float(statistic(arr))
        return value, value
    result = stats.bootstrap(
        (arr,),
        statistic,
        n_resamples=n_resamples,
        confidence_level=confidence,
        method="percentile",
        vectorized=vectorized,
        rng=rng,
    )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def paired_bootstrap_ci(
    a: npt.ArrayLike,
    b: npt.ArrayLike,
    statistic: Callable[[FloatArray, FloatArray], float],
    rng: np.random.Generator,
    n_resamples: int = 2000,
    confidence: float = 0.95,
) -> tuple[float, float]:
    """Percentile-bootstrap CI of ``statistic(a, b)`` over paired samples: ``a[i]`` and
    ``b[i]`` are one seed's values of two settings (the same layouts), and a resample draws
    seeds, keeping each pair together (``scipy.stats.bootstrap(paired=True)``)."""
    x, y = _as_values(a), _as_values(b)
    if x.size != y.size:
        raise ValueError(f"paired samples must have one length, got {x.size} and {y.size}")
    if x.size == 1:
        value = float(statistic(x, y))
        return value, value
    result = stats.bootstrap(
        (x, y),
        statistic,
        n_resamples=n_resamples,
        confidence_level=confidence,
        method="percentile",
        paired=True,
        vectorized=False,
        rng=rng,
    )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


class SeedAggregate(NamedTuple):
    """One metric over seeds: mean ± sample std, and IQM with its bootstrap CI."""

    n: int
    mean: float
    std: float
    iqm: float
    iqm_ci_low: float
    iqm_ci_high: float


def aggregate_over_seeds(
    values: npt.ArrayLike,
    rng: np.random.Generator,
    n_resamples: int = 2000,
    confidence: float = 0.95,
) -> SeedAggregate:
    """The report of one metric over seeds (docs/design.md#statistics): :func:`mean_std`,
    :func:`iqm` and the
    :func:`bootstrap_ci` of the IQM."""
    arr = _as_values(values)
    mean, std = mean_std(arr)
    low, high = bootstrap_ci(
        arr, _iqm_along, rng, n_resamples=n_resamples, confidence=confidence, vectorized=True
    )
    return SeedAggregate(
        n=int(arr.size), mean=mean, std=std, iqm=iqm(arr), iqm_ci_low=low, iqm_ci_high=high
    )


def probability_of_improvement(x: npt.ArrayLike, y: npt.ArrayLike) -> float:
    """P(X > Y) over seeds, as rliable: the share of the ``len(x) · len(y)`` pairs of one run
    of X and one of Y where X's value is higher, a tie counting one half (the Mann–Whitney U
    statistic over ``len(x) · len(y)``). 1: X beats Y on every pair; 0.5: no difference."""
    a, b = _as_values(x, "x"), _as_values(y, "y")
    greater = a[:, None] > b[None, :]
    ties = a[:, None] == b[None, :]
    return float(np.mean(greater + 0.5 * ties))


def probability_of_improvement_ci(
    x: npt.ArrayLike,
    y: npt.ArrayLike,
    rng: np.random.Generator,
    n_resamples: int = 2000,
    confidence: float = 0.95,
) -> tuple[float, float]:
    """Percentile-bootstrap CI of :func:`probability_of_improvement`: each resample draws
    ``len(x)`` runs of X and ``len(y)`` runs of Y with replacement, independently (rliable's
    stratified bootstrap, one task), from ``rng``; then the (1 ∓ confidence)/2 quantiles."""
    return average_probability_of_improvement_ci([(x, y)], rng, n_resamples, confidence)


def average_probability_of_improvement(
    tasks: Sequence[tuple[npt.ArrayLike, npt.ArrayLike]],
) -> float:
    """rliable's average probability of improvement over tasks: the mean over ``tasks`` — one
    ``(x, y)`` pair of per-seed values each, e.g. one per setting — of
    :func:`probability_of_improvement` ``(x, y)``."""
    if not tasks:
        raise ValueError("tasks must hold at least one (x, y) pair")
    return float(np.mean([probability_of_improvement(x, y) for x, y in tasks]))


def average_probability_of_improvement_ci(
    tasks: Sequence[tuple[npt.ArrayLike, npt.ArrayLike]],
    rng: np.random.Generator,
    n_resamples: int = 2000,
    confidence: float = 0.95,
) -> tuple[float, float]:
    """Percentile-bootstrap CI of :func:`average_probability_of_improvement`, stratified as
    rliable's: each resample draws, task by task in order, ``len(x)`` runs of X then ``len(y)``
    runs of Y with replacement from ``rng``, and averages the tasks' P(X > Y); then the
    (1 ∓ confidence)/2 quantiles. With one task it is :func:`probability_of_improvement_ci`."""
    if not tasks:
        raise ValueError("tasks must hold at least one (x, y) pair")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    _check_window(n_resamples, "n_resamples")
    if not 0.0 < _check_real(confidence, "confidence") < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    estimates = np.zeros(n_resamples)
    for x, y in tasks:
        a, b = _as_values(x, "x"), _as_values(y, "y")
        xs = a[rng.integers(0, a.size, size=(n_resamples, a.size))]  # (R, n_x)
        ys = b[rng.integers(0, b.size, size=(n_resamples, b.size))]  # (R, n_y)
        pairs = (xs[:, :, None] > ys[:, None, :]) + 0.5 * (xs[:, :, None] == ys[:, None, :])
        estimates += pairs.mean(axis=(1, 2))  # (R,)
    estimates /= len(tasks)
    low, high = np.quantile(estimates, [(1 - confidence) / 2, (1 + confidence) / 2])
    return float(low), float(high)


class SignTest(NamedTuple):
    """:func:`sign_test`'s result."""

    positive: int  # differences > 0
    compared: int  # differences ≠ 0
    p_greater: float  # one-sided p: "positive more often than negative"
    p_less: float  # one-sided p: "negative more often than positive"


def sign_test(differences: npt.ArrayLike) -> SignTest:
    """The exact sign test of paired differences (one per setting, e.g. sharing − no sharing
    per (N, G) cell): zeros are dropped, and the count of positive ones among the rest is
    tested against Binomial(compared, 1/2) (``scipy.stats.binomtest``), one-sided each way.
    No nonzero difference: both p-values are 1."""
    arr = _as_values(differences, "differences")
    positive, compared = int(np.sum(arr > 0)), int(np.sum(arr != 0))
    if compared == 0:
        return SignTest(0, 0, 1.0, 1.0)
    return SignTest(
        positive,
        compared,
        float(stats.binomtest(positive, compared, 0.5, alternative="greater").pvalue),
        float(stats.binomtest(positive, compared, 0.5, alternative="less").pvalue),
    )


class Trend(NamedTuple):
    """:func:`rank_trend`'s result."""

    rho: float  # Spearman's ρ; nan when x or y is constant
    p_increasing: float  # one-sided p of ρ > 0 (nan with rho)
    p_decreasing: float  # one-sided p of ρ < 0
    n: int  # pairs


def rank_trend(x: npt.ArrayLike, y: npt.ArrayLike) -> Trend:
    """Whether ``y`` grows with ``x`` (e.g. the gain of sharing with the team size N):
    Spearman's rank correlation (``scipy.stats.spearmanr``; ties get their average rank) and
    its one-sided p-values (scipy's t approximation). Needs ≥ 3 pairs."""
    a, b = _as_values(x, "x"), _as_values(y, "y")
    if a.size != b.size:
        raise ValueError(f"x and y must have one length, got {a.size} and {b.size}")
    if a.size < 3:
        raise ValueError(f"a rank trend needs at least 3 pairs, got {a.size}")
    if np.all(a == a[0]) or np.all(b == b[0]):
        return Trend(math.nan, math.nan, math.nan, int(a.size))
    up = stats.spearmanr(a, b, alternative="greater")
    down = stats.spearmanr(a, b, alternative="less")
    return Trend(float(up.statistic), float(up.pvalue), float(down.pvalue), int(a.size))
