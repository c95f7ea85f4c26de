"""Action selection (the paper's Fig. 2) and the ε1/ε2 schedule.

Fig. 2 is a tree: with probability ε1 act at random; otherwise consult the case base and reuse
a retrieved case's action; with no case, act at random with probability ε2, else take argmax Q.
IDQN (no case base) is plain ε-greedy with the ε2 schedule.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from d2cbrl.cbr import Case


class Branch(IntEnum):
    """Which leaf of Fig. 2 chose an action."""

    RANDOM_CASE = 0  # ε1 branch: random instead of consulting the case base
    CASE = 1  # a retrieved case's action (f = 1 in Eq. 10)
    RANDOM_DQN = 2  # ε2 branch: random instead of argmax Q
    DQN = 3  # argmax Q

    @property
    def is_random(self) -> bool:
        """True for both random leaves."""
        return self in (Branch.RANDOM_CASE, Branch.RANDOM_DQN)


@dataclass(frozen=True)
class Choice:
    """One agent's decision: the leaf of Fig. 2, the action, and the reused case if any."""

    branch: Branch
    action: int
    case: Case | None = None


def select_action(
    rng: np.random.Generator,
    *,
    epsilon_case: float,
    epsilon_dqn: float,
    retrieve: Callable[[], Case | None] | None,
    greedy: Callable[[], int],
    n_actions: int,
) -> Choice:
    """Fig. 2 for one agent. ``retrieve=None`` (no case base) is plain ε2-greedy (IDQN).

    ``greedy()`` is argmax Q, called only on the DQN leaf (the learner evaluates it for all
    agents in one batched forward pass, the first time an agent needs it).
    """
    if retrieve is not None:
        if rng.random() < epsilon_case:
            return Choice(Branch.RANDOM_CASE, int(rng.integers(n_actions)))
        case = retrieve()
        if case is not None:
            return Choice(Branch.CASE, case.action, case)
    if rng.random() < epsilon_dqn:
        return Choice(Branch.RANDOM_DQN, int(rng.integers(n_actions)))
    return Choice(Branch.DQN, greedy())


def decay_epsilon(epsilon: float, *, decay: float, floor: float) -> float:
    """One episode's exploration decay: ε ← max(floor, ε · decay) (Algorithm 1, line 32)."""
    return max(floor, epsilon * decay)
