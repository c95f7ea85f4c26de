"""Fig. 2: the action-selection tree, its branch probabilities, and the ε schedule."""

from collections import Counter

import numpy as np
import pytest

from d2cbrl.cbr import Case
from d2cbrl.learners import Branch, decay_epsilon, select_action

CASE = Case(problem=b"\x00" * 4, action=3, trust=0.5, steps_to_go=2, source=1, episode=0)
TRIALS = 20_000
GREEDY = 2  # what a stub argmax Q answers


def _greedy() -> int:
    return GREEDY


def _branches(retrieve, epsilon_case: float, epsilon_dqn: float, seed: int = 0) -> Counter:
    rng = np.random.default_rng(seed)
    return Counter(
        select_action(
            rng,
            epsilon_case=epsilon_case,
            epsilon_dqn=epsilon_dqn,
            retrieve=retrieve,
            greedy=_greedy,
            n_actions=4,
        ).branch
        for _ in range(TRIALS)
    )


def _close(count: int, p: float) -> bool:
    # 5 standard deviations of a binomial proportion
    return abs(count / TRIALS - p) <= 5 * np.sqrt(p * (1 - p) / TRIALS) + 1e-12


def test_no_case_found_probabilities() -> None:
    counts = _branches(lambda: None, 0.3, 0.5)
    assert _close(counts[Branch.RANDOM_CASE], 0.3)
    assert _close(counts[Branch.RANDOM_DQN], 0.7 * 0.5)
    assert _close(counts[Branch.DQN], 0.7 * 0.5)
    assert counts[Branch.CASE] == 0


def test_case_found_probabilities_and_action() -> None:
    counts = _branches(lambda: CASE, 0.3, 0.5)
    assert _close(counts[Branch.RANDOM_CASE], 0.3)
    assert _close(counts[Branch.CASE], 0.7)
    assert counts[Branch.DQN] == counts[Branch.RANDOM_DQN] == 0
    choice = select_action(
        np.random.default_rng(1),
        epsilon_case=0.0,
        epsilon_dqn=1.0,
        retrieve=lambda: CASE,
        greedy=_greedy,
        n_actions=4,
    )
    assert (choice.branch, choice.action, choice.case) == (Branch.CASE, 3, CASE)


def test_idqn_is_plain_epsilon_greedy_with_epsilon_dqn() -> None:
    counts = _branches(None, 0.9, 0.25)
    assert counts[Branch.RANDOM_CASE] == counts[Branch.CASE] == 0
    assert _close(counts[Branch.RANDOM_DQN], 0.25)
    assert _close(counts[Branch.DQN], 0.75)


def test_retrieve_is_not_consulted_on_the_epsilon_case_branch() -> None:
    calls = []
    rng = np.random.default_rng(0)
    for _ in range(200):
        select_action(
            rng,
            epsilon_case=1.0,
            epsilon_dqn=0.0,
            retrieve=lambda: calls.append(1),
            greedy=_greedy,
            n_actions=4,
        )
    assert calls == []


def test_random_actions_are_uniform_and_the_dqn_leaf_asks_argmax_q_only() -> None:
    rng = np.random.default_rng(2)
    asked: list[int] = []

    def greedy() -> int:
        asked.append(1)
        return GREEDY

    actions = Counter(
        select_action(
            rng,
            epsilon_case=1.0,
            epsilon_dqn=0.0,
            retrieve=lambda: None,
            greedy=greedy,
            n_actions=4,
        ).action
        for _ in range(TRIALS)
    )
    assert set(actions) == {0, 1, 2, 3}
    assert all(_close(actions[a], 0.25) for a in range(4))
    assert asked == []  # a random leaf never evaluates the network
    choice = select_action(
        rng, epsilon_case=0.0, epsilon_dqn=0.0, retrieve=lambda: None, greedy=greedy, n_actions=4
    )
    assert (choice.branch, choice.action, asked) == (Branch.DQN, GREEDY, [1])


def test_decay_schedule() -> None:
    eps = 0.9
    for _ in range(3):
        eps = decay_epsilon(eps, decay=0.95, floor=0.01)
    assert eps == pytest.approx(0.9 * 0.95**3)
    for _ in range(500):
        eps = decay_epsilon(eps, decay=0.95, floor=0.01)
    assert eps == 0.01
