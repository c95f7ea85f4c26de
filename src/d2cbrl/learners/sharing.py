"""What a learner's channel carries: cases (D²CBRL-DQN) or transitions (shared replay).

Both go over the same :class:`~d2cbrl.comm.Channel` — the same faults (``drop_prob``,
``delay``, ``range_limit``), the same per-message budget, the same end-of-episode rule
(``in_flight_at_end``) — and differ only in what a message is and where it goes on delivery:

* :class:`CaseSharing` — Eq. 8: the sender's ``own_tcb`` as cases; delivered cases enter the
  receiver's ``others_tcb`` (Eq. 5, second line), to be retained at the episode's end (Eq. 7).
* :class:`TransitionSharing` — shared experience (as SEAC's and SAPIENS's experience-sharing
  DQN groups): the sender's transitions of this episode, as it stored them in its own replay,
  in step order; delivered transitions enter the receiver's replay buffer at once. The
  channel's ``case_budget`` is then counted in *transitions*: a message keeps the last
  ``case_budget`` of them, those nearest the target (the channel keeps the smallest
  ``steps_to_go``, and a transition's ``steps_to_go`` is its number of steps to the end of
  the sender's episode) — the same rule as for cases.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from d2cbrl.cbr import OthersTCB, OwnTCB
from d2cbrl.rl import BatchedDQN, Transition

__all__ = [
    "CaseSharing",
    "SharedTransition",
    "Sharing",
    "TransitionSharing",
    "agent_rows",
    "episode_message",
]


class Sharing(Protocol):
    """What goes over the channel and where it lands."""

    def begin_episode(self) -> None:
        """Forget the last episode's outgoing material."""
        ...

    def record(self, transition: Transition, agent_mask: np.ndarray) -> None:
        """The step's transitions that the agents in ``agent_mask`` stored."""
        ...

    def message(self, agent: int, episode: int) -> Sequence[Any]:
        """What ``agent`` broadcasts when it reaches the target (Eq. 8)."""
        ...

    def file(self, delivered: dict[int, list[Any]]) -> None:
        """Hand delivered messages (``{receiver: items}``) to the receivers."""
        ...


class CaseSharing:
    """D²CBRL-DQN: own trajectories as cases, into the receivers' ``others_tcb``."""

    def __init__(self, own_tcbs: Sequence[OwnTCB], others_tcbs: Sequence[OthersTCB]) -> None:
        self.own_tcbs = own_tcbs
        self.others_tcbs = others_tcbs

    def begin_episode(self) -> None:
        """The temporary case bases are cleared by the learner."""

    def record(self, transition: Transition, agent_mask: np.ndarray) -> None:
        """Cases come from ``own_tcb``, not from the replay."""

    def message(self, agent: int, episode: int) -> Sequence[Any]:
        """Eq. 8: the sender's ``own_tcb`` as cases."""
        return self.own_tcbs[agent].to_cases(source=agent, episode=episode)

    def file(self, delivered: dict[int, list[Any]]) -> None:
        """Eq. 5, second line: received cases join the receiver's ``others_tcb``."""
        for receiver, cases in delivered.items():
            self.others_tcbs[receiver].receive(cases)


@dataclass(frozen=True, slots=True)
class SharedTransition:
    """One transition of one agent, as broadcast: the fields of
    :class:`~d2cbrl.rl.Transition` for that agent alone (raw grid positions), and its
    ``steps_to_go`` to the end of the sender's episode (what the channel's budget ranks by)."""

    view: np.ndarray  # (4, F, F) uint8
    position: np.ndarray | None  # (2,) raw grid coordinates, or None
    action: int
    reward: float
    next_view: np.ndarray
    next_position: np.ndarray | None
    terminated: bool
    from_case: bool
    steps_to_go: int


def episode_message(rows: Sequence[SharedTransition]) -> tuple[SharedTransition, ...]:
    """An agent's episode as a message: its transitions in step order, the k-th of L with
    ``steps_to_go = L − k`` (the last, which reached the target, has 1)."""
    total = len(rows)
    return tuple(
        SharedTransition(**{**_fields(row), "steps_to_go": total - k}) for k, row in enumerate(rows)
    )


def _fields(row: SharedTransition) -> dict[str, Any]:
    return {name: getattr(row, name) for name in SharedTransition.__slots__}


def agent_rows(
    n_agents: int, agent: int, rows: Sequence[SharedTransition]
) -> list[tuple[Transition, np.ndarray]]:
    """Each received transition as a (Transition, mask) pair that stores it in ``agent``'s
    replay alone: N-row arrays, zero except row ``agent``."""
    mask = np.zeros(n_agents, dtype=bool)
    mask[agent] = True
    out = []
    for row in rows:

        def full(value: Any, dtype: Any) -> np.ndarray:
            value = np.asarray(value, dtype=dtype)
            array = np.zeros((n_agents, *value.shape), dtype=dtype)
            array[agent] = value
            return array

        out.append(
            (
                Transition(
                    view=full(row.view, np.uint8),
                    position=None if row.position is None else full(row.position, np.int64),
                    action=full(row.action, np.int64),
                    reward=full(row.reward, np.float32),
                    next_view=full(row.next_view, np.uint8),
                    next_position=(
                        None if row.next_position is None else full(row.next_position, np.int64)
                    ),
                    terminated=full(row.terminated, np.bool_),
                    from_case=full(row.from_case, np.bool_),
                ),
                mask,
            )
        )
    return out


class TransitionSharing:
    """Shared replay: a successful agent's episode transitions, into the receivers' replays."""

    def __init__(self, n_agents: int, dqn: BatchedDQN) -> None:
        self.n_agents = n_agents
        self.dqn = dqn
        self.episode_rows: list[list[SharedTransition]] = [[] for _ in range(n_agents)]

    def begin_episode(self) -> None:
        """Each agent's record of this episode's transitions starts empty."""
        for rows in self.episode_rows:
            rows.clear()

    def record(self, transition: Transition, agent_mask: np.ndarray) -> None:
        """Copy the row of every agent in ``agent_mask`` (what it stored in its replay)."""
        for agent in np.flatnonzero(agent_mask):
            i = int(agent)
            self.episode_rows[i].append(
                SharedTransition(
                    view=transition.view[i].copy(),
                    position=None if transition.position is None else transition.position[i].copy(),
                    action=int(transition.action[i]),
                    reward=float(transition.reward[i]),
                    next_view=transition.next_view[i].copy(),
                    next_position=(
                        None
                        if transition.next_position is None
                        else transition.next_position[i].copy()
                    ),
                    terminated=bool(transition.terminated[i]),
                    from_case=bool(transition.from_case[i]),
                    steps_to_go=0,  # set when the episode is sent (episode_message)
                )
            )

    def message(self, agent: int, episode: int) -> Sequence[Any]:
        """The sender's transitions of this episode, in step order (:func:`episode_message`)."""
        return episode_message(self.episode_rows[agent])

    def file(self, delivered: dict[int, list[Any]]) -> None:
        """Received transitions enter the receiver's replay, in the order received."""
        for receiver, rows in delivered.items():
            for transition, mask in agent_rows(self.n_agents, receiver, rows):
                self.dqn.store(transition, mask)
