"""The interference columns through Algorithm 1: two agents reuse one case on a hand-drawn layout,
one reaches the target and the other runs into a wall (docs/design.md#interference)."""

from __future__ import annotations

import pytest

from d2cbrl.cbr import Case
from d2cbrl.config import TrainConfig
from d2cbrl.env import ShiftGrid, shift_grid_arguments
from d2cbrl.env.core import Action
from d2cbrl.env.layouts import Layout
from d2cbrl.learners import Branch, Choice, Learner, make_learner, problem_size
from d2cbrl.runs import run_streams
from d2cbrl.training import run_episode

# Agent 0 walks right into the target in 4 steps; agent 1 walks right into the wall until the
# step limit.
PICTURE = """
    . . . . .
    0 . . . T
    . . . . .
    1 # . . .
    . . . . .
"""
DELTAS = {"cbr.delta_plus": 0.2, "cbr.delta_minus": 0.3, "cbr.delta_zero": 0.05}
RIGHT = int(Action.RIGHT)
COLUMNS = ("cases_opposed", "cases_decayed_in_use", "trust_interference")


class Fixed:
    """A shift schedule that never shifts."""

    def __init__(self, layout: Layout) -> None:
        self._layout = layout

    def layout(self, index: int, spec: object) -> Layout:
        return self._layout


def hand_run(algo: str) -> tuple[ShiftGrid, Learner, bytes, bytes]:
    """The drawn layout and a learner of ``algo``; two made-up problems P and Q (not views)."""
    layout = Layout.from_ascii(PICTURE)
    config = TrainConfig().replace(
        **{
            "algo": algo,
            "env.grid_size": layout.grid_size,
            "env.n_agents": 2,
            "env.view_size": 5,
            "env.n_obstacles": 1,
            "env.max_steps": 12,
            "dqn.learning_starts": 1000,
            **DELTAS,
        }
    )
    env = ShiftGrid(**{**shift_grid_arguments(config.env), "shift_schedule": Fixed(layout)})
    learner = make_learner(config, run_streams(config.seed)[1])
    size = problem_size(learner.spec)
    return env, learner, bytes([7]) * size, bytes([8]) * size


def script(learner: Learner, p: bytes, q: bytes) -> None:
    """Both agents go right on a case: agent 0 always on P; agent 1 on P first, then on Q."""
    calls = [0]

    def select_actions(problems, views, positions, *, explore=True):  # type: ignore[no-untyped-def]
        first = calls[0] == 0
        calls[0] += 1
        cases = [p, p if first else q]
        right = int(Action.RIGHT)
        return [
            None if problem is None else Choice(Branch.CASE, right, Case(c, right, 0.5, 1, 0, 0))
            for problem, c in zip(problems, cases, strict=True)
        ]

    learner.select_actions = select_actions  # type: ignore[method-assign]


def interference(rows: list) -> list[tuple[int, int, float]]:
    return [tuple(row[c] for c in COLUMNS) for row in rows]


def test_a_shared_case_judged_both_ways_in_the_shared_base() -> None:
    env, learner, p, q = hand_run("dqn_sh_cbr")
    base = learner.memory.case_base  # type: ignore[attr-defined]
    base.retain([Case(p, RIGHT, 0.5, 1, 0, 0), Case(q, RIGHT, 0.5, 1, 0, 0)])
    script(learner, p, q)
    rows = run_episode(env, learner, 0, reset_seed=0)
    assert [row["success"] for row in rows] == [1, 0]
    # Agent 0 gave P +δ⁺, agent 1 then −δ⁻: P is opposed for both and agent 0 lost δ⁻ = 0.3.
    # Agent 1 also reused Q, which agent 0's success decayed by δ⁰ = 0.05.
    assert interference(rows) == [(1, 0, 0.3), (1, 1, 0.05)]
    assert base.get(p).trust == pytest.approx(0.5 + 0.2 - 0.3)
    assert base.get(q).trust == pytest.approx(0.5 - 0.05 - 0.3)
    # The next episode, played without learning, has no Revise and so no interference.
    assert interference(run_episode(env, learner, 1, learn=False)) == [(0, 0, 0.0)] * 2


def test_copies_in_distributed_bases_are_counted_and_keep_their_trust() -> None:
    env, learner, p, q = hand_run("d2cbrl")
    own, other = learner.memory.case_bases  # type: ignore[attr-defined]
    for base in (own, other):
        base.retain([Case(p, RIGHT, 0.5, 1, 0, 0), Case(q, RIGHT, 0.5, 1, 0, 0)])
    script(learner, p, q)
    rows = run_episode(env, learner, 0, reset_seed=0)
    assert [row["success"] for row in rows] == [1, 0]
    # P judged both ways, each in its own base; agent 0's success decays its own copy of Q.
    assert interference(rows) == [(1, 0, 0.0), (1, 1, 0.0)]
    assert (own.get(p).trust, own.get(q).trust) == pytest.approx((0.7, 0.45))
    assert (other.get(p).trust, other.get(q).trust) == pytest.approx((0.2, 0.2))


def test_idqn_has_no_interference_whatever_it_is_handed() -> None:
    env, learner, p, q = hand_run("idqn")
    script(learner, p, q)
    rows = run_episode(env, learner, 0, reset_seed=0)
    assert [row["success"] for row in rows] == [1, 0]
    assert interference(rows) == [(0, 0, 0.0)] * 2
