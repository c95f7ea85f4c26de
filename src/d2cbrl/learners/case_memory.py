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
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

from d2cbrl.cbr import (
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

    def retrieve(self, agent: int, problem: bytes) -> Case | None:
        """Eq. 4 for ``agent``'s case base."""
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

    def end_episode(
        self,
        episode: int,
        own_tcbs: Sequence[OwnTCB],
        others_tcbs: Sequence[OthersTCB],
        reused: Sequence[set[bytes]],
        success: Sequence[bool],
    ) -> None:
        """Revise (Eq. 6) then Retain (Eq. 7), after each episode."""
        ...

    def interference(self, reused: Sequence[set[bytes]], success: Sequence[bool]) -> Interference:
        """What the coming Revise does to each agent's reused cases through the other agents'
        outcomes (:mod:`d2cbrl.cbr.interference`); call before :meth:`end_episode`."""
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


class NoCaseMemory:
    """IDQN: the DQN alone."""

    uses_cases = False

    def retrieve(self, agent: int, problem: bytes) -> Case | None:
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

    def end_episode(
        self,
        episode: int,
        own_tcbs: Sequence[OwnTCB],
        others_tcbs: Sequence[OthersTCB],
        reused: Sequence[set[bytes]],
        success: Sequence[bool],
    ) -> None:
        """Nothing to revise or retain."""

    def interference(self, reused: Sequence[set[bytes]], success: Sequence[bool]) -> Interference:
        """None: there are no cases."""
        return no_interference(len(success))

    def state_dict(self) -> dict[str, Any]:
        """No state."""
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """No state."""
        if state:
            raise ValueError("IDQN checkpoint has unexpected case-memory state")


class SharedCaseMemory:
    """DQN_Sh(CBR): one case base shared by every agent."""

    uses_cases = True

    def __init__(self, problem_size: int, *, exact: bool, cbr: CBRConfig) -> None:
        self.case_base = CaseBase(problem_size, exact=exact, config=cbr)

    def retrieve(self, agent: int, problem: bytes) -> Case | None:
        """Every agent retrieves from the one shared base."""
        return self.case_base.retrieve(problem)

    def size(self, agent: int) -> int:
        """Size of the shared base."""
        return len(self.case_base)

    def team_size(self) -> int:
        """Size of the one shared base (not N times it)."""
        return len(self.case_base)

    def held(self, agent: int, layout_start: int) -> tuple[int, int]:
        """Counted in the shared base: stale cases, and those of the other agents."""
        base = self.case_base
        return base.produced_before(layout_start), base.produced_by_others(agent)

    def end_episode(
        self,
        episode: int,
        own_tcbs: Sequence[OwnTCB],
        others_tcbs: Sequence[OthersTCB],
        reused: Sequence[set[bytes]],
        success: Sequence[bool],
    ) -> None:
        """Unified Revise: Eq. 6 once per agent outcome (agent order); then Retain every
        successful agent's trajectory (no channel: nothing is received)."""
        for agent_reused, agent_success in zip(reused, success, strict=True):
            self.case_base.revise(agent_reused, agent_success, episode=episode)
        candidates: list[Case] = []
        for agent, (own, others) in enumerate(zip(own_tcbs, others_tcbs, strict=True)):
            candidates += retain_candidates(
                own,
                others,
                success=success[agent],
                agent=agent,
                episode=episode,
            )
        self.case_base.retain(candidates)

    def interference(self, reused: Sequence[set[bytes]], success: Sequence[bool]) -> Interference:
        """Every agent's outcome revises the one base: interference on the reused case itself."""
        return shared_base_interference(self.case_base, reused, success)

    def state_dict(self) -> dict[str, Any]:
        """The shared base."""
        return {"shared": self.case_base.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore the shared base."""
        if set(state) != {"shared"}:
            raise ValueError("DQN_Sh(CBR) checkpoint must hold exactly one shared case base")
        self.case_base.load_state_dict(state["shared"])


class DistributedCaseMemory:
    """D²CBRL-DQN: one case base per agent (Multi-agent/Multi-case-base)."""

    uses_cases = True

    def __init__(self, n_agents: int, problem_size: int, *, exact: bool, cbr: CBRConfig) -> None:
        self.case_bases = [CaseBase(problem_size, exact=exact, config=cbr) for _ in range(n_agents)]

    def retrieve(self, agent: int, problem: bytes) -> Case | None:
        """Each agent retrieves from its own base only."""
        return self.case_bases[agent].retrieve(problem)

    def size(self, agent: int) -> int:
        """Size of the agent's own base."""
        return len(self.case_bases[agent])

    def team_size(self) -> int:
        """Sum of the N own bases (a case held by two agents counts twice)."""
        return sum(len(case_base) for case_base in self.case_bases)

    def held(self, agent: int, layout_start: int) -> tuple[int, int]:
        """Counted in the agent's own base: stale cases, and those it received."""
        base = self.case_bases[agent]
        return base.produced_before(layout_start), base.produced_by_others(agent)

    def end_episode(
        self,
        episode: int,
        own_tcbs: Sequence[OwnTCB],
        others_tcbs: Sequence[OthersTCB],
        reused: Sequence[set[bytes]],
        success: Sequence[bool],
    ) -> None:
        """Per agent: Revise with its own outcome, then Retain own ∪ received (Eq. 7)."""
        for agent, case_base in enumerate(self.case_bases):
            case_base.revise(reused[agent], success[agent], episode=episode)
            case_base.retain(
                retain_candidates(
                    own_tcbs[agent],
                    others_tcbs[agent],
                    success=success[agent],
                    agent=agent,
                    episode=episode,
                )
            )

    def interference(self, reused: Sequence[set[bytes]], success: Sequence[bool]) -> Interference:
        """Each base is revised by its owner only: the events counted are on copies."""
        return distributed_interference(self.case_bases, reused, success)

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
