"""Bounded memories (docs/design.md#bounded-memories): ``cbr.max_cases`` caps every case base of a
learner, in a run."""

import numpy as np
import pytest

from d2cbrl.cbr import Case, OthersTCB, OwnTCB, case_bytes, make_problem
from d2cbrl.config import CBRConfig
from d2cbrl.learners import DistributedCaseMemory, SharedCaseMemory
from d2cbrl.training import train
from tiny_configs import tiny


def _case(i: int, episode: int, source: int = 0) -> Case:
    return Case(bytes([i, 0, 0, 0]), i % 4, 0.5, 1 + i % 5, source, episode)


def test_each_memory_caps_each_of_its_bases_and_stamps_the_reuse_episode() -> None:
    cbr = CBRConfig(max_cases=3)
    shared = SharedCaseMemory(4, exact=True, cbr=cbr)
    distributed = DistributedCaseMemory(2, 4, exact=True, cbr=cbr)
    for memory in (shared, distributed):
        for episode in range(5):
            own = [OwnTCB(), OwnTCB()]
            others = [OthersTCB(), OthersTCB()]
            others[0].receive([_case(10 * episode + k, episode, 1) for k in range(4)])
            others[1].receive([_case(10 * episode + k + 5, episode, 0) for k in range(2)])
            memory.end_episode(episode, own, others, [set(), set()], [False, False])
            assert all(memory.size(agent) <= 3 for agent in (0, 1))
    assert shared.team_size() == 3 and distributed.team_size() == 3 + 3
    stored = distributed.case_bases[0].cases()[0].problem
    distributed.end_episode(9, [OwnTCB(), OwnTCB()], [OthersTCB(), OthersTCB()],
                            [{stored}, set()], [True, True])  # fmt: skip
    assert distributed.case_bases[0].last_used(stored) == 9


@pytest.mark.parametrize("algo", ["dqn_sh_cbr", "d2cbrl"])
def test_a_bounded_run_never_holds_more_than_k_cases(algo: str) -> None:
    k = 4
    bounded = train(tiny(algo, episodes=8, **{"cbr.max_cases": k}), threads=1)
    unbounded = train(tiny(algo, episodes=8), threads=1)
    sizes = np.array([row["case_base_size"] for row in bounded.episodes])
    assert sizes.max() == k  # the cap binds …
    assert max(row["case_base_size"] for row in unbounded.episodes) > k  # … where it would not
    team = np.array([row["team_case_base_size"] for row in bounded.episodes])
    assert team.max() <= (k if algo == "dqn_sh_cbr" else 2 * k)


def test_case_bytes_is_the_problem_plus_five_8_byte_fields() -> None:
    view = np.zeros((4, 5, 5), dtype=np.uint8)
    assert case_bytes(4, 5, False) == len(make_problem(view)) + 40 == 140
    assert case_bytes(4, 5, True) == len(make_problem(view, np.array([1, 2]))) + 40 == 156
