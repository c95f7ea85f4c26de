"""POGEMA's benchmark metrics per episode, from the episode table's rows (success, length).

POGEMA (Skrynnik et al.) scores a multi-agent pathfinding episode by the team, not by the
agent. With ``on_target="finish"`` an agent that reaches its goal leaves the map, so its row's
``length`` is the number of steps it acted, and an agent that never arrives acted until the
horizon (:mod:`d2cbrl.env.pogema`). Per episode:

========================  ==================================================================
metric                    definition (one episode, its N rows)
========================  ==================================================================
:func:`isr`               individual success rate: the share of agents that reached their goal
:func:`csr`               cooperative success rate: 1 when every agent did, else 0
:func:`sum_of_costs`      SoC: the sum of the agents' ``length``
:func:`makespan`          the longest ``length``: the episode's own length
========================  ==================================================================

Each returns one value per episode, episodes in ascending order; a run's number is the mean
over its episodes (:func:`average_benchmark`). Since every episode has a row per agent, the
mean ISR of a run is its success rate (:func:`~d2cbrl.metrics.success_rate`).
:func:`conflicts_per_agent_episode` is the mean of the ``conflicts`` column (moves another
agent blocked), None for a table written before that column existed.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from d2cbrl.episodes import Episodes, check_table
from d2cbrl.metrics.per_run import Table

__all__ = [
    "BenchmarkSummary",
    "average_benchmark",
    "conflicts_per_agent_episode",
    "csr",
    "isr",
    "makespan",
    "sum_of_costs",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


def _by_episode(a: Episodes) -> tuple[IntArray, int]:
    """Each row's episode index among the table's episodes (ascending), and their number."""
    episodes, index = np.unique(a["episode"], return_inverse=True)
    return index, int(episodes.size)


def isr(table: Table) -> FloatArray:
    """ISR per episode: successful agents / agents in the episode."""
    a = check_table(table)
    index, n = _by_episode(a)
    reached = np.bincount(index, weights=a["success"].astype(np.float64), minlength=n)
    return reached / np.bincount(index, minlength=n)


def csr(table: Table) -> FloatArray:
    """CSR per episode: 1.0 when every agent of the episode reached its goal, else 0.0."""
    a = check_table(table)
    index, n = _by_episode(a)
    failed = np.bincount(index, weights=(a["success"] == 0).astype(np.float64), minlength=n)
    return (failed == 0).astype(np.float64)


def sum_of_costs(table: Table) -> IntArray:
    """SoC per episode: the sum of the agents' ``length`` (steps each acted)."""
    a = check_table(table)
    index, n = _by_episode(a)
    total = np.zeros(n, dtype=np.int64)
    np.add.at(total, index, a["length"])
    return total


def makespan(table: Table) -> IntArray:
    """Makespan per episode: the longest agent ``length``."""
    a = check_table(table)
    index, n = _by_episode(a)
    longest = np.zeros(n, dtype=np.int64)
    np.maximum.at(longest, index, a["length"])
    return longest


def conflicts_per_agent_episode(table: Table) -> float | None:
    """Mean ``conflicts`` (moves blocked by another agent) over all (agent, episode) rows;
    None for a table without that column."""
    a = check_table(table)
    return float(np.mean(a["conflicts"])) if a.has("conflicts") else None


class BenchmarkSummary(NamedTuple):
    """A run's benchmark metrics: each the mean of its per-episode values."""

    isr: float
    csr: float
    sum_of_costs: float
    makespan: float


def average_benchmark(table: Table) -> BenchmarkSummary:
    """The mean over episodes of :func:`isr`, :func:`csr`, :func:`sum_of_costs` and
    :func:`makespan` (the table validated once)."""
    a = check_table(table)
    return BenchmarkSummary(
        isr=float(np.mean(isr(a))),
        csr=float(np.mean(csr(a))),
        sum_of_costs=float(np.mean(sum_of_costs(a))),
        makespan=float(np.mean(makespan(a))),
    )
