"""Where cases live: the shared base of DQN_Sh(CBR) vs. the per-agent bases of D²CBRL-DQN."""

import pytest

from d2cbrl.cbr import Case, OthersTCB, OwnTCB
from d2cbrl.config import CBRConfig
from d2cbrl.learners import DistributedCaseMemory, NoCaseMemory, SharedCaseMemory

SIZE = 4
CBR = CBRConfig()


def problem(i: int) -> bytes:
    return bytes([i, 0, 0, 0])


def case(i: int, steps: int = 3, source: int = 0) -> Case:
    return Case(
        problem=problem(i), action=i % 4, trust=0.5, steps_to_go=steps, source=source, episode=0
    )


def tcbs(n: int) -> tuple[list[OwnTCB], list[OthersTCB]]:
    return [OwnTCB() for _ in range(n)], [OthersTCB() for _ in range(n)]


def test_shared_base_is_revised_once_per_agent_outcome() -> None:
    memory = SharedCaseMemory(SIZE, exact=True, cbr=CBR)
    memory.case_base.retain([case(1), case(2), case(3)])
    own, others = tcbs(2)
    # agent 0 reused case 1 and succeeded; agent 1 reused case 2 and failed
    memory.end_episode(1, own, others, reused=[{problem(1)}, {problem(2)}], success=[True, False])
    trust = {c.problem[0]: c.trust for c in memory.case_base.cases()}
    assert trust[1] == pytest.approx(0.5 + CBR.delta_plus)  # reused & success (agent 0)
    assert trust[2] == pytest.approx(
        0.5 - CBR.delta_zero - CBR.delta_minus
    )  # 0 decays it, 1 failed
    assert trust[3] == pytest.approx(0.5 - CBR.delta_zero)  # only agent 0 succeeded
    # both succeed, nobody reuses: every case loses δ⁰ twice (the unified-trust interference)
    memory.end_episode(2, own, others, reused=[set(), set()], success=[True, True])
    trust = {c.problem[0]: c.trust for c in memory.case_base.cases()}
    assert trust[3] == pytest.approx(0.5 - 3 * CBR.delta_zero)


def test_shared_base_retains_every_successful_agents_trajectory() -> None:
    memory = SharedCaseMemory(SIZE, exact=True, cbr=CBR)
    own, others = tcbs(2)
    own[0].add(problem(1), 0)
    own[1].add(problem(2), 1)
    own[1].add(problem(3), 2)
    memory.end_episode(0, own, others, reused=[set(), set()], success=[True, True])
    assert {c.problem[0]: (c.source, c.steps_to_go) for c in memory.case_base.cases()} == {
        1: (0, 1),
        2: (1, 2),
        3: (1, 1),
    }
    assert memory.size(0) == memory.size(1) == 3
    assert memory.retrieve(1, problem(1)).source == 0  # agent 1 uses agent 0's case


def test_failed_trajectory_is_not_retained() -> None:
    memory = DistributedCaseMemory(2, SIZE, exact=True, cbr=CBR)
    own, others = tcbs(2)
    own[0].add(problem(1), 0)
    memory.end_episode(0, own, others, reused=[set(), set()], success=[False, False])
    assert memory.size(0) == memory.size(1) == 0


def test_distributed_bases_are_revised_and_retained_per_agent() -> None:
    memory = DistributedCaseMemory(2, SIZE, exact=True, cbr=CBR)
    memory.case_bases[0].retain([case(1)])
    memory.case_bases[1].retain([case(1)])
    own, others = tcbs(2)
    own[0].add(problem(5), 3)
    others[1].receive(own[0].to_cases(source=0, episode=0))  # agent 1 received it
    memory.end_episode(0, own, others, reused=[set(), {problem(1)}], success=[True, False])
    t0 = {c.problem[0]: c.trust for c in memory.case_bases[0].cases()}
    t1 = {c.problem[0]: c.trust for c in memory.case_bases[1].cases()}
    assert t0[1] == pytest.approx(0.5 - CBR.delta_zero)  # agent 0: not reused & success
    assert t1[1] == pytest.approx(
        0.5 - CBR.delta_minus
    )  # agent 1: reused & failure, own outcome only
    # Eq. 7: agent 1 failed, yet retains what it received; agent 0 retains its own success
    assert 5 in t0 and 5 in t1
    assert memory.case_bases[1].get(problem(5)).source == 0


@pytest.mark.parametrize("kind", ["shared", "distributed"])
def test_received_counts_each_agents_own_received_cases_at_retain(kind: str) -> None:
    """Agent 0 succeeds with its own problem 1 and receives problems 1 (4 steps: its own,
    1 step, is stored first and stays), 5 (new) and 6 (3 steps: replaces the planted 6);
    agent 1 fails and receives problems 7 (new) and 5 with 2 steps: new in its own base, and
    in the shared base a replacement of the 3-step copy that agent 0's candidates just stored."""
    memory = (
        SharedCaseMemory(SIZE, exact=True, cbr=CBR)
        if kind == "shared"
        else DistributedCaseMemory(2, SIZE, exact=True, cbr=CBR)
    )
    for agent in (0, 1):
        base = memory.case_base if kind == "shared" else memory.case_bases[agent]
        base.retain([case(6, steps=8, source=agent)])
    assert memory.received(0) == memory.received(1) == (0, 0, 0)  # before any end_episode
    own, others = tcbs(2)
    own[0].add(problem(1), 0)
    others[0].receive([case(1, steps=4, source=1), case(5, source=1), case(6, source=1)])
    others[1].receive([case(7, source=0), case(5, steps=2, source=0)])
    memory.end_episode(0, own, others, reused=[set(), set()], success=[True, False])
    if kind == "shared":  # agent 0's 1, 5, 6 first; agent 1's 5 has fewer steps: replaces
        assert memory.received(0) == (3, 1, 1) and memory.received(1) == (2, 1, 1)
    else:
        assert memory.received(0) == (3, 1, 1) and memory.received(1) == (2, 2, 0)
    assert NoCaseMemory().received(0) == (0, 0, 0)


def test_state_round_trip_and_mismatch() -> None:
    memory = DistributedCaseMemory(2, SIZE, exact=False, cbr=CBR)
    memory.case_bases[1].retain([case(7)])
    other = DistributedCaseMemory(2, SIZE, exact=False, cbr=CBR)
    other.load_state_dict(memory.state_dict())
    assert other.case_bases[1].cases() == memory.case_bases[1].cases()
    with pytest.raises(ValueError, match="3 case bases"):
        DistributedCaseMemory(3, SIZE, exact=False, cbr=CBR).load_state_dict(memory.state_dict())
    with pytest.raises(ValueError, match="shared"):
        SharedCaseMemory(SIZE, exact=False, cbr=CBR).load_state_dict(memory.state_dict())
    with pytest.raises(ValueError):
        NoCaseMemory().load_state_dict(memory.state_dict())
