"""Adaptation after each layout shift, per run (docs/design.md#adaptation; beyond the paper).

Per (agent, layout ≥ 1): :func:`recovery_after_shift` (episodes until the rolling success rate
reaches :data:`RECOVERY_THRESHOLD`), :func:`adaptation_after_shift` (that recovery, zero-shot
success and AUC20), :func:`post_shift_anatomy` (failures, collisions and those on a case's
action, over the first :data:`POST_SHIFT_EPISODES` episodes) and
:func:`by_episode_after_shift`; each with its mean over the run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from d2cbrl.episodes import check_table
from d2cbrl.metrics._checks import _check_threshold, _check_window
from d2cbrl.metrics.per_run import BoolArray, FloatArray, IntArray, Table, _agent_layout_groups

__all__ = [
    "AUC_EPISODES",
    "POST_SHIFT_BINS",
    "POST_SHIFT_EPISODES",
    "RECOVERY_THRESHOLD",
    "RECOVERY_WINDOW",
    "Adaptation",
    "AdaptationSummary",
    "PostShift",
    "PostShiftSummary",
    "Recovery",
    "RecoverySummary",
    "ShiftMeans",
    "adaptation_after_shift",
    "average_adaptation_after_shift",
    "average_post_shift_anatomy",
    "average_recovery_after_shift",
    "by_episode_after_shift",
    "post_shift_anatomy",
    "recovery_after_shift",
    "shift_means",
]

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
