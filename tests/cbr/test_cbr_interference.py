"""Interference in Revise (Eq. 6): the three counters on hand-made cases, with δ⁺, δ⁻, δ⁰ all
different so that a counter using the wrong one fails."""

import numpy as np
import pytest

from d2cbrl.cbr import Case, CaseBase, distributed_interference, shared_base_interference
from d2cbrl.cbr.interference import decayed_in_use, opposed_cases, trust_removed_by_others
from d2cbrl.config import CBRConfig

SIZE = 4
A, B, C, D = (bytes([k] * SIZE) for k in (1, 2, 3, 4))
DELTAS = {"delta_plus": 0.2, "delta_minus": 0.3, "delta_zero": 0.05}
CONFIG = CBRConfig(t_init=0.5, **DELTAS)

# Agent 0 reused A and B and succeeded, agent 1 reused A and failed, agent 2 reused C and
# succeeded.
REUSED = [{A, B}, {A}, {C}]
SUCCESS = [True, False, True]


def base_with(*problems: bytes) -> CaseBase:
    base = CaseBase(SIZE, exact=True, config=CONFIG)
    base.retain([Case(p, 0, 0.5, 1, 0, 0) for p in problems])  # each at t_init = 0.5
    return base


def test_opposed_cases_are_reused_problems_another_agent_reused_with_the_other_outcome() -> None:
    assert [opposed_cases(i, REUSED, SUCCESS) for i in range(3)] == [1, 1, 0]  # A, A, —
    # Two agents that both fail (or both succeed) with A do not oppose each other.
    assert opposed_cases(0, [{A}, {A}], [False, False]) == 0
    assert opposed_cases(0, [{A}, {A}], [True, True]) == 0


def test_decayed_in_use_counts_a_case_another_agent_succeeded_without() -> None:
    shared = [{A, B, C}] * 3  # every agent's Revise acts on the whole shared base
    # Agent 0: A and B decayed by agent 2; agent 1: A by agent 2 (agent 0 reused A: +δ⁺, no
    # decay); agent 2: C by agent 0.
    assert [decayed_in_use(i, REUSED, SUCCESS, shared) for i in range(3)] == [2, 1, 1]
    # A failure decays nothing; only bases that hold the problem can decay it.
    assert decayed_in_use(0, [{A}, set()], [True, False], [{A}, {A}]) == 0
    assert decayed_in_use(0, [{A}, set()], [False, True], [{A}, {B}]) == 0
    assert decayed_in_use(0, [{A}, set()], [False, True], [{A}, {A}]) == 1


def test_trust_removed_by_others_replays_eq6_in_agent_order() -> None:
    trust = {A: 0.5, B: 0.5, C: 0.5}
    removed = [trust_removed_by_others(i, trust, REUSED, SUCCESS, **DELTAS) for i in range(3)]
    # A: 0.5 →(agent 0, +δ⁺) 0.7 →(agent 1, −δ⁻) 0.4 →(agent 2, −δ⁰) 0.35
    # B: 0.5 →(+δ⁺) 0.7 →(failure, not reused: unchanged) 0.7 →(−δ⁰) 0.65
    # C: 0.5 →(−δ⁰) 0.45 → 0.45 →(+δ⁺) 0.65
    # Agent 0 loses δ⁻ + δ⁰ on A and δ⁰ on B; agent 1 δ⁰ on A (agent 0's +δ⁺ is no loss);
    # agent 2 δ⁰ on C.
    assert removed == [0.4, 0.05, 0.05]


def test_trust_removed_counts_the_change_after_clipping_at_zero() -> None:
    # D at 0.25: agent 0 fails with it (−δ⁻ → clipped to 0), then agent 1's failure removes
    # nothing more. Agent 1 lost 0.25 to agent 0, not δ⁻ = 0.3; agent 0 lost nothing to agent 1.
    removed = [trust_removed_by_others(i, {D: 0.25}, [{D}, {D}], [False, False], **DELTAS)
               for i in range(2)]  # fmt: skip
    assert removed == [0.0, 0.25]


def test_shared_base_interference_matches_what_revise_then_does() -> None:
    base = base_with(A, B, C)
    before = base.state_dict()
    measured = shared_base_interference(base, REUSED, SUCCESS)
    assert all(
        np.array_equal(v, before[k])
        for k, v in base.state_dict().items()
        if isinstance(v, np.ndarray)
    )  # fmt: skip  (measuring changes nothing)
    assert measured.cases_opposed.tolist() == [1, 1, 0]
    assert measured.cases_decayed_in_use.tolist() == [2, 1, 1]
    assert measured.trust_interference.tolist() == [0.4, 0.05, 0.05]
    for agent_reused, agent_success in zip(REUSED, SUCCESS, strict=True):
        base.revise(agent_reused, agent_success)  # what SharedCaseMemory.end_episode does
    trust = {c.problem: c.trust for c in base.cases()}
    assert trust == pytest.approx({A: 0.35, B: 0.65, C: 0.65})


def test_distributed_interference_counts_copies_and_moves_no_trust() -> None:
    # Agent 0 holds A and B, agent 1 a copy of A, agent 2 C and a copy of B.
    bases = [base_with(A, B), base_with(A), base_with(C, B)]
    measured = distributed_interference(bases, REUSED, SUCCESS)
    assert measured.cases_opposed.tolist() == [1, 1, 0]  # A judged both ways, in two bases
    # Agent 0: agent 2's success decays agent 2's copy of B (A is not in agent 2's base);
    # agent 1: agent 0 reused its A; agent 2: agent 0 holds no C.
    assert measured.cases_decayed_in_use.tolist() == [1, 0, 0]
    assert measured.trust_interference.tolist() == [0.0, 0.0, 0.0]
