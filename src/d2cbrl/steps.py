"""The bookkeeping of Algorithm 1's loop, apart from the algorithm (:mod:`d2cbrl.training`).

:func:`stack_observations` turns the environment's observations into the learner's arrays;
:class:`StepOutcome` is one environment step as the loop saw it (what the learner stores and
observers are shown). :class:`EpisodeTally` adds up what each step did per agent (return,
length, success, collisions, conflicts, which leaf of Fig. 2 chose each action) and, at the
episode's end, joins them with what the learner holds (cases reused, the interference its
Revise measured, case-base sizes, messages) into one row per agent with the columns of
:data:`d2cbrl.episodes.EPISODE_COLUMNS`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from d2cbrl.learners import Branch, Choice, Learner
from d2cbrl.runs import EpisodeRows

__all__ = ["EpisodeTally", "StepOutcome", "stack_observations", "step_outcome"]


def stack_observations(
    observations: Mapping[str, Mapping[str, np.ndarray]],
    names: list[str],
    mask: np.ndarray,
    learner: Learner,
) -> tuple[np.ndarray, np.ndarray | None]:
    """The observations of the agents in ``mask`` (``names`` in agent order) as ``learner``
    takes them: views (N,C,F,F) uint8 and positions (N,2) int64, or None without global
    coordinates. Rows of agents outside ``mask`` stay zero (neither acted for nor stored)."""
    n = len(names)
    views = np.zeros((n, *learner.spec.view_shape), dtype=np.uint8)
    positions = np.zeros((n, 2), dtype=np.int64) if learner.config.env.global_coords else None
    for i in np.flatnonzero(mask):
        obs = observations[names[i]]
        views[i] = obs["view"]
        if positions is not None:
            positions[i] = obs["position"]
    return views, positions


class StepOutcome(NamedTuple):
    """One environment step of an episode, per agent; zero for agents already done.

    ``reward`` is the environment's (float64; the replay stores it as float32)."""

    step: int
    choices: Sequence[Choice | None]  # lines 7–21: None for an agent already done
    cells: np.ndarray  # (N, 2) int64: the cells before line 22
    next_cells: np.ndarray  # (N, 2) int64: after it (an agent already done keeps its cell)
    action: np.ndarray  # (N,) int64: the action executed
    reward: np.ndarray  # (N,) float64
    terminated: np.ndarray  # (N,) bool
    from_case: np.ndarray  # (N,) bool: the action came from a case (f_i of Eq. 10)
    collision: np.ndarray  # (N,) bool
    reached: np.ndarray  # (N,) bool: reached its target at this step
    conflict: np.ndarray  # (N,) bool: another agent blocked its move (the info's ``conflict``)


def step_outcome(
    step: int,
    names: Sequence[str],
    choices: Sequence[Choice | None],
    cells: np.ndarray,
    rewards: Mapping[str, float],
    terminations: Mapping[str, bool],
    infos: Mapping[str, Mapping[str, Any]],
) -> StepOutcome:
    """Step ``step`` from the environment's results by agent name (``names`` in agent
    order); ``cells`` (N, 2) are the agents' cells before it."""
    n = len(names)
    next_cells = cells.copy()
    action = np.zeros(n, dtype=np.int64)
    reward = np.zeros(n, dtype=np.float64)
    terminated, from_case, collision, reached, conflict = (
        np.zeros(n, dtype=bool) for _ in range(5)
    )
    for i, choice in enumerate(choices):
        if choice is None:
            continue
        agent, info = names[i], infos[names[i]]
        action[i], reward[i], terminated[i] = choice.action, rewards[agent], terminations[agent]
        from_case[i] = choice.branch is Branch.CASE
        collision[i], reached[i] = info["collision"], info["reached_target"]
        conflict[i] = info.get("conflict", False)  # an optional key of the protocol
        next_cells[i] = info["position"]
    return StepOutcome(
        step, choices, cells.copy(), next_cells, action, reward, terminated, from_case,
        collision, reached, conflict,
    )  # fmt: skip


class EpisodeTally:
    """Per-agent counters of one episode, (N,) arrays, and the facts of its start: the ε1, ε2
    it is played with (the learner's, when it is made), each agent's ``shortest_path`` and
    ``layout_start``, the first episode of its layout (a case produced before it is stale)."""

    def __init__(self, learner: Learner, shortest_path: list[int], layout_start: int = 0) -> None:
        self.learner, self.shortest_path = learner, shortest_path
        self.layout_start = layout_start
        self.epsilons = (learner.epsilon_case, learner.epsilon_dqn)
        n = learner.n_agents
        self.ret = np.zeros(n, dtype=np.float64)
        self.length = np.zeros(n, dtype=np.int64)
        self.success = np.zeros(n, dtype=bool)
        self.collisions = np.zeros(n, dtype=np.int64)
        self.case_collisions = np.zeros(n, dtype=np.int64)  # collisions on a case's action
        self.conflicts = np.zeros(n, dtype=np.int64)  # moves blocked by another agent
        self.stale = np.zeros(n, dtype=np.int64)  # case steps whose case predates the layout
        self.received = np.zeros(n, dtype=np.int64)  # case steps whose case is another's
        self.branch_counts = np.zeros((n, len(Branch)), dtype=np.int64)

    def add(self, outcome: StepOutcome) -> None:
        """Count one step of every agent that acted in it."""
        for i, choice in enumerate(outcome.choices):
            if choice is None:
                continue
            collision = bool(outcome.collision[i])
            self.ret[i] += outcome.reward[i]
            self.length[i] += 1
            self.collisions[i] += collision
            self.case_collisions[i] += collision and choice.branch is Branch.CASE
            self.conflicts[i] += bool(outcome.conflict[i])
            self.branch_counts[i, choice.branch] += 1
            case = choice.case
            if case is not None and choice.branch is Branch.CASE:
                self.stale[i] += case.episode < self.layout_start
                self.received[i] += case.source != i
            if outcome.reached[i]:
                self.success[i] = True

    def rows(self, episode: int, layout: int) -> EpisodeRows:
        """The rows of ``episode`` (played on ``layout``) in ``episodes.csv``, one per agent,
        with what the learner holds at its end."""
        learner, epsilons, shortest_path = self.learner, self.epsilons, self.shortest_path
        sent, received = learner.messages()
        uses_cases = learner.memory.uses_cases
        team_cases = learner.team_case_base_size()
        interference = learner.interference
        rows: EpisodeRows = []
        for i in range(learner.n_agents):
            counts = self.branch_counts[i]
            stale_held, received_held = learner.cases_held(i, self.layout_start)
            delivered, added, replaced = learner.memory.received(i)
            own_trust, received_trust = learner.memory.mean_trust(i)
            rows.append(
                {
                    "episode": episode,
                    "agent": i,
                    "return": float(self.ret[i]),
                    "length": int(self.length[i]),
                    "success": int(self.success[i]),
                    "collisions": int(self.collisions[i]),
                    "case_collisions": int(self.case_collisions[i]),
                    "conflicts": int(self.conflicts[i]),
                    "n_random": int(counts[Branch.RANDOM_CASE] + counts[Branch.RANDOM_DQN]),
                    "n_case": int(counts[Branch.CASE]),
                    "n_case_stale": int(self.stale[i]),
                    "n_case_received": int(self.received[i]),
                    "n_dqn": int(counts[Branch.DQN]),
                    "cases_reused": len(learner.reused[i]),
                    "cases_opposed": int(interference.cases_opposed[i]),
                    "cases_decayed_in_use": int(interference.cases_decayed_in_use[i]),
                    "trust_interference": float(interference.trust_interference[i]),
                    "case_base_size": learner.case_base_size(i),
                    "team_case_base_size": team_cases,
                    "stale_cases_held": stale_held,
                    "received_cases_held": received_held,
                    "cases_received": delivered,
                    "received_added": added,
                    "received_replaced": replaced,
                    "own_cases_trust": own_trust,
                    "received_cases_trust": received_trust,
                    "messages_sent": int(sent[i]),
                    "messages_received": int(received[i]),
                    "epsilon_case": float(epsilons[0]) if uses_cases else 0.0,  # IDQN has no ε1
                    "epsilon_dqn": float(epsilons[1]),
                    "layout": int(layout),
                    "shortest_path": shortest_path[i],
                }
            )
        return rows
