"""Interference among agents in Revise (Eq. 6): what other agents' outcomes do to the cases an
agent reused (docs/design.md#interference).

The paper explains DQN_Sh(CBR)'s weaker results by "mutual interference among agents,
stemming from its unified trust value decrement strategy (Eq. 6)": one shared base is revised
with every agent's outcome, so a case that served one agent well can lose trust because another
agent failed with it (−δ⁻) or succeeded without it (−δ⁰). These functions measure that, per
agent and episode, from what Revise is handed — the problems each agent reused, each agent's
success — and, for the trust, the reused cases' trust before Revise. They only read; nothing
here changes a case base.

For agent ``i`` with reused problems ``R_i`` and outcome ``s_i``:

* :func:`opposed_cases` — problems of ``R_i`` that another agent ``j`` also reused with the
  opposite outcome (``s_j != s_i``): Eq. 6 moves their trust one way for ``i`` (+δ⁺ or −δ⁻) and
  the other way for ``j``.
* :func:`decayed_in_use` — problems of ``R_i`` whose case another agent's Revise decays: ``j``
  succeeded, did not reuse the problem, and ``j``'s Revise acts on a case of it (−δ⁰).
* :func:`trust_removed_by_others` — the trust the other agents' Revise steps remove from the
  cases of ``R_i``, each step's actual change after clipping to [0, 1], summed (increases by
  others are not subtracted). Agents are applied in agent order, as the shared base does.

In one shared base every agent's Revise acts on every case, so the counts are interference on
the very case the agent retrieves from. With one base per agent (D²CBRL-DQN) agent ``j``'s
Revise acts only on ``j``'s base, so :func:`distributed_interference` counts the same events on
*copies*: problem ``p`` held in both bases (through received cases, or learnt by both), judged
oppositely or decayed in ``j``'s base while ``i`` reused its own copy. No trust leaves ``i``'s
base through them: its ``trust_interference`` is 0 by construction.
"""

from __future__ import annotations

from collections.abc import Collection, Container, Mapping, Sequence
from typing import NamedTuple

import numpy as np

from d2cbrl.cbr.case_base import CaseBase
from d2cbrl.cbr.rules import TRUST_DECIMALS, revise_trust

__all__ = [
    "Interference",
    "decayed_in_use",
    "distributed_interference",
    "no_interference",
    "opposed_cases",
    "shared_base_interference",
    "trust_removed_by_others",
]


class Interference(NamedTuple):
    """One episode's interference, one entry per agent (see the module doc)."""

    cases_opposed: np.ndarray  # (N,) int64
    cases_decayed_in_use: np.ndarray  # (N,) int64
    trust_interference: np.ndarray  # (N,) float64


def no_interference(n_agents: int) -> Interference:
    """All zeros: no case base (IDQN), or no Revise (an episode played without learning)."""
    return Interference(
        np.zeros(n_agents, dtype=np.int64),
        np.zeros(n_agents, dtype=np.int64),
        np.zeros(n_agents, dtype=np.float64),
    )


def opposed_cases(agent: int, reused: Sequence[Collection[bytes]], success: Sequence[bool]) -> int:
    """How many problems ``agent`` reused were also reused by another agent with the opposite
    outcome (Eq. 6: +δ⁺ for the one that succeeded, −δ⁻ for the one that failed)."""
    others = [j for j in range(len(success)) if j != agent and success[j] != success[agent]]
    return sum(any(p in reused[j] for j in others) for p in reused[agent])


def decayed_in_use(
    agent: int,
    reused: Sequence[Collection[bytes]],
    success: Sequence[bool],
    held: Sequence[Container[bytes]],
) -> int:
    """How many problems ``agent`` reused had a case decayed by another agent's success (Eq. 6,
    −δ⁰): an agent ``j`` that succeeded without reusing the problem, whose Revise acts on a case
    of it (``held[j]``: the problems of the base ``j``'s outcome revises)."""
    others = [j for j in range(len(success)) if j != agent and success[j]]
    return sum(any(p in held[j] and p not in reused[j] for j in others) for p in reused[agent])


def trust_removed_by_others(
    agent: int,
    trust: Mapping[bytes, float],
    reused: Sequence[Collection[bytes]],
    success: Sequence[bool],
    *,
    delta_plus: float,
    delta_minus: float,
    delta_zero: float,
) -> float:
    """The trust the other agents' outcomes remove from the cases ``agent`` reused, in one
    shared base revised once per agent outcome in agent order (Eq. 6, clipped to [0, 1]).

    ``trust``: the base's trust of each problem before Revise (problems ``agent`` reused that it
    lacks are skipped, as Revise skips them). Each other agent's step counts its actual
    decrease, ``max(0, before − after)``; the sum is rounded to the trust grid
    (:data:`~d2cbrl.cbr.rules.TRUST_DECIMALS`).
    """
    removed = 0.0
    for problem in sorted(p for p in reused[agent] if p in trust):  # a fixed order
        value = trust[problem]
        for j, (reused_j, success_j) in enumerate(zip(reused, success, strict=True)):
            revised = revise_trust(
                value,
                reused=problem in reused_j,
                success=success_j,
                delta_plus=delta_plus,
                delta_minus=delta_minus,
                delta_zero=delta_zero,
            )
            if j != agent:
                removed += max(0.0, value - revised)
            value = revised
    return float(np.round(removed, TRUST_DECIMALS))


def shared_base_interference(
    case_base: CaseBase, reused: Sequence[Collection[bytes]], success: Sequence[bool]
) -> Interference:
    """DQN_Sh(CBR): every agent's outcome revises ``case_base`` — call before its Revise."""
    n = len(success)
    trust = {}
    for agent_reused in reused:
        for problem in agent_reused:
            case = case_base.get(problem)
            if case is not None:
                trust[problem] = case.trust
    c = case_base.config
    held = [case_base] * n
    return Interference(
        np.array([opposed_cases(i, reused, success) for i in range(n)], dtype=np.int64),
        np.array([decayed_in_use(i, reused, success, held) for i in range(n)], dtype=np.int64),
        np.array(
            [
                trust_removed_by_others(
                    i,
                    trust,
                    reused,
                    success,
                    delta_plus=c.delta_plus,
                    delta_minus=c.delta_minus,
                    delta_zero=c.delta_zero,
                )
                for i in range(n)
            ],
            dtype=np.float64,
        ),
    )


def distributed_interference(
    case_bases: Sequence[CaseBase], reused: Sequence[Collection[bytes]], success: Sequence[bool]
) -> Interference:
    """D²CBRL-DQN: agent ``j``'s outcome revises only ``case_bases[j]`` — the counts are of
    copies (see the module doc); no trust leaves another agent's base."""
    n = len(success)
    return Interference(
        np.array([opposed_cases(i, reused, success) for i in range(n)], dtype=np.int64),
        np.array(
            [decayed_in_use(i, reused, success, case_bases) for i in range(n)], dtype=np.int64
        ),
        np.zeros(n, dtype=np.float64),
    )
