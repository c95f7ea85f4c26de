"""Interference in Revise, per run (beyond the paper; docs/design.md#interference).

From the episode table's ``cases_opposed``, ``cases_decayed_in_use`` and ``trust_interference``
(absent from files written before them: every function here then raises a ValueError naming
the column). An agent-episode *has interference* when any of the three is positive: another
agent's outcome in the same Revise moved (or, for D²CBRL-DQN, would have moved in one shared
base) the trust of a case it reused.

* :func:`interference_summary` — how often, how much, and the success of agent-episodes that
  reused a case with and without interference: in the same episode (partly by definition:
  ``cases_opposed`` needs an agent that failed, ``cases_decayed_in_use`` one that succeeded)
  and, after a success with cases, in the agent's next episode on the same layout (what the
  moved trust can affect).
* :func:`interference_by_layout` — per layout, the share of agent-episodes with interference
  and the failure rate: the points of a correlation across layouts.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from d2cbrl.episodes import Episodes, check_table
from d2cbrl.metrics.per_run import BoolArray, FloatArray, Table

__all__ = [
    "INTERFERENCE_COLUMNS",
    "InterferenceSummary",
    "has_interference",
    "interference_by_layout",
    "interference_summary",
]

#: The episode table's interference columns (one schema addition).
INTERFERENCE_COLUMNS: tuple[str, ...] = (
    "cases_opposed",
    "cases_decayed_in_use",
    "trust_interference",
)


class InterferenceSummary(NamedTuple):
    """:func:`interference_summary` of one run; rates are fractions, None where no row counts."""

    reused: float  # share of agent-episodes that reused at least one case
    interfered: float  # share of agent-episodes with interference
    opposed: float  # mean cases_opposed per agent-episode
    decayed: float  # mean cases_decayed_in_use per agent-episode
    trust_removed: float  # mean trust_interference per agent-episode
    success_with: float | None  # success of agent-episodes that reused a case, with interference
    success_without: float | None  # ... and without
    next_success_with: float | None  # after a success with cases: the next episode's, with ...
    next_success_without: float | None  # ... and without interference


def _checked(table: Table) -> Episodes:
    a = check_table(table)
    for name in INTERFERENCE_COLUMNS:
        if not a.has(name):
            raise ValueError(f"table has no column {name!r} (written before it was added)")
    return a


def has_interference(table: Table) -> BoolArray:
    """Per row: whether any of :data:`INTERFERENCE_COLUMNS` is positive."""
    a = _checked(table)
    return (
        (a["cases_opposed"] > 0) | (a["cases_decayed_in_use"] > 0) | (a["trust_interference"] > 0)
    )


def _rate(success: np.ndarray, mask: BoolArray) -> float | None:
    return float(success[mask].mean()) if mask.any() else None


def interference_summary(table: Table) -> InterferenceSummary:
    """How often and how much interference a run had, and the success with and without it
    (see the module doc). The with/without rates are over agent-episodes that reused a case
    (interference needs one); the next-episode rates are over those that also succeeded — the
    cases had just served the agent, and another agent's outcome took trust from them or not —
    paired with the same agent's next episode if it is on the same layout."""
    a = _checked(table)
    interfered = has_interference(a)
    reused = a["cases_reused"] > 0
    success = a["success"].astype(np.float64)
    worked = reused & (a["success"] == 1)  # the agent succeeded with the cases it reused
    order = np.lexsort((a["episode"], a["agent"]))  # by agent, then episode
    same = (a["agent"][order][1:] == a["agent"][order][:-1]) & (
        a["layout"][order][1:] == a["layout"][order][:-1]
    )
    now, then = order[:-1][same], order[1:][same]  # row pairs (episode, the agent's next)
    return InterferenceSummary(
        reused=float(reused.mean()),
        interfered=float(interfered.mean()),
        opposed=float(a["cases_opposed"].mean()),
        decayed=float(a["cases_decayed_in_use"].mean()),
        trust_removed=float(a["trust_interference"].mean()),
        success_with=_rate(success, reused & interfered),
        success_without=_rate(success, reused & ~interfered),
        next_success_with=_rate(success[then], (worked & interfered)[now]),
        next_success_without=_rate(success[then], (worked & ~interfered)[now]),
    )


def interference_by_layout(table: Table) -> tuple[FloatArray, FloatArray]:
    """Per layout of the run (ascending index): the share of agent-episodes with interference,
    and the failure rate (1 − success rate); two ``(n_layouts,)`` arrays."""
    a = _checked(table)
    interfered = has_interference(a)
    layouts = np.unique(a["layout"])
    share = np.array([interfered[a["layout"] == k].mean() for k in layouts], dtype=np.float64)
    failure = np.array(
        [1.0 - a["success"][a["layout"] == k].mean() for k in layouts], dtype=np.float64
    )
    return share, failure
