"""Where cases live and how they travel: the one thing the three learners differ in.

* :class:`NoCaseMemory` — IDQN: no cases at all.
* :class:`SharedCaseMemory` — DQN_Sh(CBR): one centralised case base (as in QCBRL); every agent
  retrieves from it, every agent's episode outcome revises it (the paper's "unified trust
  update"), and every successful agent's own trajectory is retained into it.
* :class:`DistributedCaseMemory` — D²CBRL-DQN: one case base per agent; each agent revises with
  its own outcome and retains its own successful trajectory plus the cases it received (Eq. 7).

All three satisfy :class:`CaseMemory`; the learner composes one with a DQN and, for D²CBRL-DQN,
a :class:`~d2cbrl.comm.Channel`.

``cbr.max_cases = K`` bounds every case base (D²CBRL-DQN: each agent's own; DQN_Sh(CBR): the one
shared base) to K cases after each Retain (:mod:`d2cbrl.cbr.case_base`, bounded memories).

``cbr.on_collision = "distrust"`` (beyond the paper, docs/design.md#distrust-on-collision): the
learner hands each agent's *distrusted* cases — reused ones whose action ran it into an
obstacle this episode — to :meth:`CaseMemory.retrieve` (never returned to that agent again this
episode) and to :meth:`CaseMemory.end_episode` (revised for that agent as reused in a failed
episode). With the default ``"keep"`` both are empty.

What Retain does with the cases an agent received (beyond the paper, docs/design.md#metrics):
after each :meth:`CaseMemory.end_episode`, :meth:`CaseMemory.received` gives per agent the
cases delivered to it that episode and how many of them Retain added as new problems or let
replace a stored case; :meth:`CaseMemory.mean_trust` the mean trust of the cases it can
retrieve from, its own and those another agent produced.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Collection, Sequence
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from d2cbrl.cbr import (
    ADDED,
    REPLACED,
    Case,
    CaseBase,
    Interference,
    OthersTCB,
    OwnTCB,
    distributed_interference,
    merge_temporary,
    no_interference,
    shared_base_interference,
)
from d2cbrl.config import CBRConfig


class CaseMemory(Protocol):
    """The case-storage strategy of a learner."""

    uses_cases: bool

    def retrieve(
        self, agent: int, problem: bytes, distrusted: Collection[bytes] = ()
    ) -> Case | None:
        """Eq. 4 for ``agent``'s case base, never one of the ``distrusted`` problems."""
        ...

    def size(self, agent: int) -> int:
        """Number of cases ``agent`` can retrieve from."""
        ...

    def team_size(self) -> int:
        """Number of cases the whole team stores."""
        ...

    def held(self, agent: int, layout_start: int) -> tuple[int, int]:
        """Of the cases ``agent`` can retrieve from: (those produced before episode
        ``layout_start``, those another agent produced)."""
        ...

    def mean_trust(self, agent: int) -> tuple[float, float]:
        """Mean trust of the cases ``agent`` can retrieve from: (those it produced, those
        another agent produced); 0.0 for a kind it holds none of."""
        ...

    def received(self, agent: int) -> tuple[int, int, int]:
        """Of the last :meth:`end_episode`: (cases delivered to ``agent``, those of them its
        Retain added as new problems, those that replaced a stored case)."""
        ...

    def end_episode(
        self,
        episode: int,
        own_tcbs: Sequence[OwnTCB],
        others_tcbs: Sequence[OthersTCB],
        reused: Sequence[set[bytes]],
        success: Sequence[bool],
        distrusted: Sequence[Collection[bytes]] = (),
    ) -> None:
        """Revise (Eq. 6) then Retain (Eq. 7), after each episode; ``distrusted`` (per agent,
        or empty: none) are revised for their agent as reused in a failed episode."""
        ...

    def interference(
        self,
        reused: Sequence[set[bytes]],
        success: Sequence[bool],
        distrusted: Sequence[Collection[bytes]] = (),
    ) -> Interference:
        """What the coming Revise does to each agent's reused cases through the other agents'
        outcomes (:mod:`d2cbrl.cbr.interference`); call before :meth:`end_episode`, with the
        same ``distrusted``."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue (numpy arrays and primitives)."""
        ...

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`."""
        ...


def retain_candidates(
    own: OwnTCB, others: OthersTCB, *, success: bool, agent: int, episode: int
) -> list[Case]:
    """Eq. 7's TCB_i: the own trajectory if the agent succeeded, then the received cases."""
    own_cases = own.to_cases(source=agent, episode=episode) if success else []
    return merge_temporary(own_cases, others.cases())


def received_counts(outcomes: npt.NDArray[np.int8], n_received: int) -> tuple[int, int, int]:
    """(delivered, added, replaced) of the last ``n_received`` candidates — the received
    cases, which :func:`retain_candidates` puts last — of a Retain's ``outcomes``."""
    tail = outcomes[len(outcomes) - n_received :]
    return n_received, int(np.count_nonzero(tail == ADDED)), int(np.count_nonzero(tail == REPLACED))


class NoCaseMemory:
    """IDQN: the DQN alone."""

    uses_cases = False

    def retrieve(
        self, agent: int, problem: bytes, distrusted: Collection[bytes] = ()
    ) -> Case | None:
        """Never a case."""
        return None

    def size(self, agent: int) -> int:
        """Always 0."""
        return 0

    def team_size(self) -> int:
        """Always 0."""
        return 0

    def held(self, agent: int, layout_start: int) -> tuple[int, int]:
        """No cases."""
        return 0, 0

    def mean_trust(self, agent: int) -> tuple[float, float]:
        """No cases."""
        return 0.0, 0.0

    def received(self, agent: int) -> tuple[int, int, int]:
        """Nothing is received."""
        return 0, 0, 0

    def end_episode(
        self,
        episode: int,
        own_tcbs: Sequence[OwnTCB],
        others_tcbs: Sequence[OthersTCB],
        reused: Sequence[set[bytes]],
        success: Sequence[bool],
        distrusted: Sequence[Collection[bytes]] = (),
    ) -> None:
        """Nothing to revise or retain."""

    def interference(
        self,
        reused: Sequence[set[bytes]],
        success: Sequence[bool],
        distrusted: Sequence[Collection[bytes]] = (),
    ) -> Interference:
        """None: there are no cases."""
        return no_interference(len(success))

    def state_dict(self) -> dict[str, Any]:
        """No state."""
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """No state."""
        if state:
            raise ValueError("IDQN checkpoint has unexpected case-memory state")


class _CaseBaseMemory(ABC):
    """What the two case memories share: every question about an agent's cases is asked of
    the case base it retrieves from (:meth:`base`) — DQN_Sh(CBR)'s one shared base,
    D²CBRL-DQN's own."""

    uses_cases = True

    def __init__(self) -> None:
        self._received: dict[int, tuple[int, int, int]] = {}

    @abstractmethod
    def base(self, agent: int) -> CaseBase:
        """The case base ``agent`` retrieves from."""

    def retrieve(
        self, agent: int, problem: bytes, distrusted: Collection[bytes] = ()
    ) -> Case | None:
        """Eq. 4 in the agent's base, never one of the ``distrusted`` problems."""
        return self.base(agent).retrieve(problem, distrusted)

    def size(self, agent: int) -> int:
        """Size of the agent's base."""
        return len(self.base(agent))

    def held(self, agent: int, layout_start: int) -> tuple[int, int]:
        """Counted in the agent's base: the stale cases (produced before ``layout_start``),
        and those another agent produced (D²CBRL-DQN: those it received)."""
        base = self.base(agent)
        return base.produced_before(layout_start), base.produced_by_others(agent)

    def mean_trust(self, agent: int) -> tuple[float, float]:
        """In the agent's base: the mean trust of the cases it produced, of the others'."""
        return self.base(agent).mean_trust(agent)

    def received(self, agent: int) -> tuple[int, int, int]:
        """Of the agent's part of the last Retain (DQN_Sh(CBR) has no channel: nothing,
        unless cases were put in an agent's ``others_tcb`` by hand)."""
        return self._received.get(agent, (0, 0, 0))


class SharedCaseMemory(_CaseBaseMemory):
    """DQN_Sh(CBR): one case base shared by every agent."""

    def __init__(self, problem_size: int, *, exact: bool, cbr: CBRConfig) -> None:
        super().__init__()
        self.case_base = CaseBase(problem_size, exact=exact, config=cbr)

    def base(self, agent: int) -> CaseBase:
        """The one shared base, whoever asks."""
        return self.case_base

    def team_size(self) -> int:
        """Size of the one shared base (not N times it)."""
        return len(self.case_base)

    def end_episode(
        self,
        episode: int,
        own_tcbs: Sequence[OwnTCB],
        others_tcbs: Sequence[OthersTCB],
        reused: Sequence[set[bytes]],
        success: Sequence[bool],
        distrusted: Sequence[Collection[bytes]] = (),
    ) -> None:
        """Unified Revise: Eq. 6 once per agent outcome (agent order); then Retain every
        successful agent's trajectory (no channel: nothing is received)."""
        for agent, (agent_reused, agent_success) in enumerate(zip(reused, success, strict=True)):
            collided = distrusted[agent] if distrusted else ()
            self.case_base.revise(agent_reused, agent_success, episode=episode, collided=collided)
        candidates: list[Case] = []
        ends: list[int] = []  # where each agent's candidates end
        for agent, (own, others) in enumerate(zip(own_tcbs, others_tcbs, strict=True)):
            candidates += retain_candidates(
                own,
                others,
                success=success[agent],
                agent=agent,
                episode=episode,
            )
            ends.append(len(candidates))
        outcomes = self.case_base.retain(candidates)
        self._received = {
            agent: received_counts(outcomes[:end], len(others))
            for agent, (end, others) in enumerate(zip(ends, others_tcbs, strict=True))
        }

    def interference(
        self,
        reused: Sequence[set[bytes]],
        success: Sequence[bool],
        distrusted: Sequence[Collection[bytes]] = (),
    ) -> Interference:
        """Every agent's outcome revises the one base: interference on the reused case itself."""
        return shared_base_interference(self.case_base, reused, success, distrusted)

    def state_dict(self) -> dict[str, Any]:
        """The shared base."""
        return {"shared": self.case_base.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore the shared base."""
        if set(state) != {"shared"}:
            raise ValueError("DQN_Sh(CBR) checkpoint must hold exactly one shared case base")
        self.case_base.load_state_dict(state["shared"])


class DistributedCaseMemory(_CaseBaseMemory):
    """D²CBRL-DQN: one case base per agent (Multi-agent/Multi-case-base)."""

    def __init__(self, n_agents: int, problem_size: int, *, exact: bool, cbr: CBRConfig) -> None:
        super().__init__()
        self.case_bases = [CaseBase(problem_size, exact=exact, config=cbr) for _ in range(n_agents)]

    def base(self, agent: int) -> CaseBase:
        """The agent's own base."""
        return self.case_bases[agent]

    def team_size(self) -> int:
        """Sum of the N own bases (a case held by two agents counts twice)."""
        return sum(len(case_base) for case_base in self.case_bases)

    def end_episode(
        self,
        episode: int,
        own_tcbs: Sequence[OwnTCB],
        others_tcbs: Sequence[OthersTCB],
        reused: Sequence[set[bytes]],
        success: Sequence[bool],
        distrusted: Sequence[Collection[bytes]] = (),
    ) -> None:
        """Per agent: Revise with its own outcome, then Retain own ∪ received (Eq. 7)."""
        for agent, case_base in enumerate(self.case_bases):
            collided = distrusted[agent] if distrusted else ()
            case_base.revise(reused[agent], success[agent], episode=episode, collided=collided)
            outcomes = case_base.retain(
                retain_candidates(
                    own_tcbs[agent],
                    others_tcbs[agent],
                    success=success[agent],
                    agent=agent,
                    episode=episode,
                )
            )
            self._received[agent] = received_counts(outcomes, len(others_tcbs[agent]))

    def interference(
        self,
        reused: Sequence[set[bytes]],
        success: Sequence[bool],
        distrusted: Sequence[Collection[bytes]] = (),
    ) -> Interference:
        """Each base is revised by its owner only: the events counted are on copies."""
        return distributed_interference(self.case_bases, reused, success, distrusted)

    def state_dict(self) -> dict[str, Any]:
        """One entry per agent."""
        return {"per_agent": [cb.state_dict() for cb in self.case_bases]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore every agent's base."""
        bases = state.get("per_agent")
        if not isinstance(bases, list) or len(bases) != len(self.case_bases):
            raise ValueError(f"D²CBRL-DQN checkpoint must hold {len(self.case_bases)} case bases")
        for case_base, cb_state in zip(self.case_bases, bases, strict=True):
            case_base.load_state_dict(cb_state)
