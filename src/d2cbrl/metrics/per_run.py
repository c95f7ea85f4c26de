"""The paper's per-run metrics from one episode table (paper §VI-A (i)–(iii), Fig. 5).

Average reward, success rate, stored cases (per agent and team), episode length, total steps,
per-agent means, and steps to convergence per (agent, layout). Each takes a table as rows, as
columns or as validated :class:`~d2cbrl.episodes.Episodes` and validates it once
(:func:`~d2cbrl.episodes.check_table`). Adaptation after a shift: :mod:`.after_shift`.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import NamedTuple, TypeAlias

import numpy as np
import numpy.typing as npt

from d2cbrl.episodes import Episodes, EpisodeTable, check_table
from d2cbrl.metrics._checks import _check_length_factor, _check_window

__all__ = [
    "Convergence",
    "ConvergenceSummary",
    "Table",
    "average_episode_length",
    "average_reward",
    "average_steps_to_convergence",
    "per_agent_average_reward",
    "per_agent_success_rate",
    "steps_to_convergence",
    "stored_cases",
    "stored_cases_team",
    "success_rate",
    "total_steps",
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
