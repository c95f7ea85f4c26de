"""Algorithm 1 where the parts meet: which value reaches which component, what the loop hands
the learner and when, on hand-drawn layouts with scripted or recorded decisions."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from d2cbrl.cbr import Case
from d2cbrl.config import TrainConfig
from d2cbrl.env import ShiftGrid, shift_grid_arguments
from d2cbrl.env.core import Action
from d2cbrl.env.layouts import Layout
from d2cbrl.learners import Branch, Choice, Learner, make_learner
from d2cbrl.rl import Transition
from d2cbrl.runs import run_streams
from d2cbrl.training import make_env, run_episode, train
from tiny_configs import tiny


class Fixed:
    """A shift schedule that never shifts: every layout is ``layout``."""

    def __init__(self, layout: Layout) -> None:
        self._layout = layout

    def layout(self, index: int, spec: object) -> Layout:
        return self._layout


def _hand_run(
    picture: str, *, view_size: int = 5, max_steps: int = 20, **changes: object
) -> tuple[ShiftGrid, Learner]:
    layout = Layout.from_ascii(picture)
    config = TrainConfig().replace(
        **{
            "algo": "d2cbrl",
            "env.grid_size": layout.grid_size,
            "env.n_agents": layout.n_agents,
            "env.view_size": view_size,
            "env.n_obstacles": int(layout.obstacles.sum()),
            "env.max_steps": max_steps,
            "dqn.learning_starts": 1000,
            **changes,
        }
    )
    arguments = {**shift_grid_arguments(config.env), "shift_schedule": Fixed(layout)}
    env = ShiftGrid(**arguments)  # on the drawn layout
    return env, make_learner(config, run_streams(config.seed)[1])


def _script(learner: Learner, action: Action, branch: Branch = Branch.RANDOM_CASE) -> None:
    """Every active agent takes ``action`` on ``branch`` (a case branch carries a case)."""
    case = Case(b"\x00", int(action), 0.5, 1, 0, 0) if branch is Branch.CASE else None

    def select_actions(problems, views, positions, *, explore=True):  # type: ignore[no-untyped-def]
        return [None if p is None else Choice(branch, int(action), case) for p in problems]

    learner.select_actions = select_actions  # type: ignore[method-assign]


OPEN_FLOOR = """
    . . . . . . . . .
    . . . . . . . . .
    . . . . . . . . .
    . . . . . . . . .
    0 . . . . . . . T
    . . . . . . . . .
    . . . . . . . . .
    . . . . . . . . .
    . . . . . . . . .
"""


# ---------------------------------------------------------------- loop erasure


@pytest.mark.parametrize(("erasure", "expected_len"), [("displacement", 8), ("view", 5)])
def test_loop_erasure_across_distinct_cells_with_identical_views(
    erasure: str, expected_len: int
) -> None:
    # Walking right along row 4 of an empty grid with a 5×5 view: cells (4,2)…(4,5) all show
    # the same open floor. They are four different cells, not a loop.
    env, learner = _hand_run(OPEN_FLOOR, **{"cbr.loop_erasure": erasure})
    _script(learner, Action.RIGHT)
    rows = run_episode(env, learner, 0, reset_seed=0)
    assert rows[0]["success"] == 1 and rows[0]["length"] == 8
    own = learner.own_tcbs[0]
    assert len(own) == expected_len
    first = own.to_cases(source=0, episode=0)[0]  # the start cell's case
    assert first.steps_to_go == expected_len  # 8 = the real distance along the path


def test_loop_erasure_with_coordinates_is_by_problem_whatever_the_option() -> None:
    env, learner = _hand_run(OPEN_FLOOR, **{"cbr.loop_erasure": "view", "env.global_coords": True})
    _script(learner, Action.RIGHT)
    run_episode(env, learner, 0, reset_seed=0)
    assert len(learner.own_tcbs[0]) == 8  # the position makes every problem distinct


# ---------------------------------------------------------------- collisions

WALL = """
    . . . . .
    . . . . .
    0 # . . T
    . . . . .
    . . . . .
"""


@pytest.mark.parametrize(
    ("rule", "length", "ret"), [("stay", 20, -51.0 * 20), ("terminate", 1, -51.0)]
)
def test_collision_rule_stay_or_terminate(rule: str, length: int, ret: float) -> None:
    env, learner = _hand_run(WALL, **{"env.collision": rule})
    _script(learner, Action.RIGHT)  # straight into the obstacle
    (row,) = run_episode(env, learner, 0, reset_seed=0)
    assert (row["length"], row["return"], row["success"]) == (length, ret, 0)
    assert row["collisions"] == length


@pytest.mark.parametrize(("branch", "from_cases"), [(Branch.CASE, 20), (Branch.RANDOM_CASE, 0)])
def test_case_collisions_count_only_collisions_on_a_cases_action(
    branch: Branch, from_cases: int
) -> None:
    env, learner = _hand_run(WALL)
    _script(learner, Action.RIGHT, branch)
    (row,) = run_episode(env, learner, 0, reset_seed=0)
    assert (row["collisions"], row["case_collisions"]) == (20, from_cases)


# ---------------------------------------------------------------- what the learner is handed


def test_stored_transitions_carry_eq10_flag_and_the_executed_action() -> None:
    config = tiny(episodes=4, **{"exploration.epsilon_case": 0.3})
    env, learner = make_env(config), make_learner(config, run_streams(config.seed)[1])
    chosen: list[list[Choice | None]] = []
    stored: list[tuple[Transition, np.ndarray]] = []
    select, store = learner.select_actions, learner.store

    def record_select(*args, **kwargs):  # type: ignore[no-untyped-def]
        chosen.append(select(*args, **kwargs))
        return chosen[-1]

    def record_store(transition: Transition, mask: np.ndarray) -> None:
        stored.append((transition, mask.copy()))
        store(transition, mask)

    learner.select_actions = record_select  # type: ignore[method-assign]
    learner.store = record_store  # type: ignore[method-assign]
    for episode in range(config.episodes):
        run_episode(env, learner, episode, reset_seed=env_seed(config) if episode == 0 else None)
    assert len(chosen) == len(stored)
    n_case = 0
    for choices, (transition, mask) in zip(chosen, stored, strict=True):
        assert mask.tolist() == [c is not None for c in choices]
        for i, c in enumerate(choices):
            if c is not None:
                assert transition.action[i] == c.action
                assert transition.from_case[i] == (c.branch is Branch.CASE)
                n_case += c.branch is Branch.CASE
    assert n_case > 0  # the flag was exercised both ways


def env_seed(config: TrainConfig) -> int:
    return run_streams(config.seed)[0]


def test_reuse_records_the_retrieved_cases_problem_not_the_query() -> None:
    # Nearest-neighbour retrieval: the reused case's problem differs from the observation's.
    # Revise must credit the stored case (δ⁺ on success), which it finds by its own problem.
    config = tiny()
    learner = make_learner(config, run_streams(config.seed)[1])
    learner.begin_episode(0, np.zeros((2, 2), dtype=np.int64))
    query, stored = b"\x00" * 100, b"\x01" + b"\x00" * 99
    case = Case(stored, 2, 0.5, 3, 1, 0)
    learner.reuse([query, None], [Choice(Branch.CASE, 2, case), None], np.zeros((2, 2), np.int64))
    assert learner.reused[0] == {stored}
    assert learner.own_tcbs[0].pairs() == [(query, 2)]  # the experience is the agent's own


def test_messages_arrive_the_step_after_they_are_sent_before_that_steps_actions() -> None:
    # Eq. 9: CommO_j(t) = CommA_i(t − 1): a message sent at step t is in the receivers'
    # others_tcb when they choose their actions of step t + 1 — not at t, not after.
    config = tiny(episodes=12, **{"env.max_steps": 60})
    env, learner = make_env(config), make_learner(config, run_streams(config.seed)[1])
    assert learner.channel is not None
    events: list[tuple[str, int]] = []  # ("send" | "deliver", step) and ("act", step)
    steps = {"now": -1}
    broadcast, deliver, select = (
        learner.channel.broadcast,
        learner.channel.deliver,
        learner.select_actions,
    )

    def record_broadcast(step, sender, cases, cells):  # type: ignore[no-untyped-def]
        events.append(("send", step))
        broadcast(step, sender, cases, cells)

    def record_deliver(step):  # type: ignore[no-untyped-def]
        out = deliver(step)
        events.extend([("deliver", step)] * len(out))
        return out

    def record_select(*args, **kwargs):  # type: ignore[no-untyped-def]
        steps["now"] += 1
        events.append(("act", steps["now"]))
        return select(*args, **kwargs)

    learner.channel.broadcast = record_broadcast  # type: ignore[method-assign]
    learner.channel.deliver = record_deliver  # type: ignore[method-assign]
    learner.select_actions = record_select  # type: ignore[method-assign]
    for episode in range(config.episodes):
        steps["now"] = -1
        events.append(("episode", episode))
        run_episode(env, learner, episode, reset_seed=env_seed(config) if episode == 0 else None)
    deliveries = 0
    last_send, last_act = None, -1
    for kind, step in events:
        if kind == "episode":
            last_send, last_act = None, -1
        elif kind == "send":
            last_send = step
        elif kind == "act":
            last_act = step
        elif kind == "deliver":
            deliveries += 1
            assert last_send == step - 1, (last_send, step)  # sent at t, delivered at t + 1 ...
            assert last_act == step - 1, (last_act, step)  # ... before step t + 1's actions
    assert deliveries > 0, "no message was delivered during an episode"


def test_both_successful_agents_receive_the_others_path() -> None:
    # The last finisher's broadcast is delivered before Retain
    # (docs/design.md#messages-in-flight-at-the-episode-end, the default).
    config = tiny(episodes=15, **{"env.max_steps": 60})
    rows = train(config).episodes
    both = [
        e for e in range(config.episodes) if all(r["success"] for r in rows if r["episode"] == e)
    ]
    assert both, "no episode in which both agents succeeded"
    for e in both:
        assert all(r["messages_received"] > 0 for r in rows if r["episode"] == e)
    literal = train(config.replace(**{"channel.in_flight_at_end": "drop"})).episodes
    last_lost = [
        e
        for e in range(config.episodes)
        if all(r["success"] for r in literal if r["episode"] == e)
        and min(r["messages_received"] for r in literal if r["episode"] == e) == 0
    ]
    assert last_lost, "under the literal reading the last finisher's message is lost"


# ---------------------------------------------------------------- schedules and config wiring


@pytest.mark.parametrize("algo", ["d2cbrl", "idqn"])
def test_rows_show_the_papers_epsilon_schedule(algo: str) -> None:
    config = tiny(algo, episodes=8, **{"exploration.decay": 0.5, "exploration.floor": 0.05})
    rows = train(config).episodes
    for row in rows:
        expected = max(0.05, 0.9 * 0.5 ** row["episode"])
        assert row["epsilon_dqn"] == pytest.approx(expected)
        assert row["epsilon_case"] == (pytest.approx(expected) if algo == "d2cbrl" else 0.0)


@pytest.mark.parametrize("coords", [False, True])
def test_every_config_section_reaches_its_component(coords: bool) -> None:
    config = tiny(
        **{
            "env.global_coords": coords,
            "env.collision": "terminate",
            "cbr.epsilon_d": 2.5,
            "cbr.theta_min": 0.2,
            "cbr.t_init": 0.6,
            "cbr.retrieval_ties": "oldest",
            "channel.drop_prob": 0.25,
            "channel.delay": 3,
            "channel.in_flight_at_end": "drop",
            "dqn.gamma": 0.8,
            "dqn.lr": 0.01,
        }
    )
    env, learner = make_env(config), make_learner(config, run_streams(config.seed)[1])
    assert (env.collision, env.global_coords) == ("terminate", coords)
    for case_base in learner.memory.case_bases:  # type: ignore[attr-defined]
        assert case_base.config is config.cbr
        assert case_base.exact is coords  # exact retrieval if and only if global coordinates
    assert learner.own_tcbs[0].t_init == 0.6
    assert learner.channel is not None and learner.channel.config is config.channel
    assert learner.dqn.config is config.dqn
    assert learner.dqn.optimizer.param_groups[0]["lr"] == 0.01
    shared = make_learner(config.replace(algo="dqn_sh_cbr"), run_streams(0)[1])
    assert shared.memory.case_base.exact is coords  # type: ignore[attr-defined]
    assert shared.channel is None


# ---------------------------------------------------------------- stale and received cases

TWO_ON_THE_FLOOR = """
    . . . . .
    0 . . . T
    . . . . .
    1 . . . .
    . . . . .
"""


@pytest.mark.parametrize("algo", ["d2cbrl", "dqn_sh_cbr"])
@pytest.mark.parametrize(
    ("produced", "source", "stale", "received"),
    [(3, 0, True, False), (10, 1, False, True)],
    ids=["stale_own", "fresh_received"],
)
def test_case_steps_count_as_stale_or_received_by_the_case_reused(
    algo: str, produced: int, source: int, stale: bool, received: bool
) -> None:
    """Episode 10 with layouts of 5 episodes plays layout 2, which began at episode 10: a case
    made in episode 3 is stale there; one made by agent 1 is received for agent 0. The held
    counts are those of the base agent 0 retrieves from after Retain: two planted cases of
    agent 1 made in episode 10, one of agent 0 made in episode 3 (stale, own), plus agent 0's
    own new trajectory (fresh, own)."""
    env, learner = _hand_run(TWO_ON_THE_FLOOR, algo=algo, **{"env.shift_every": 5})
    memory = learner.memory
    base = memory.case_bases[0] if algo == "d2cbrl" else memory.case_base
    size = base.problem_size
    base.retain(
        [
            Case(bytes([7]) * size, 0, 0.9, 3, 1, 10),
            Case(bytes([8]) * size, 0, 0.9, 3, 1, 10),
            Case(bytes([9]) * size, 0, 0.9, 3, 0, 3),
        ]
    )
    case = Case(b"\x00", int(Action.RIGHT), 0.5, 1, source, produced)

    def select_actions(problems, views, positions, *, explore=True):  # type: ignore[no-untyped-def]
        return [
            None if p is None else Choice(Branch.CASE, int(Action.RIGHT), case) for p in problems
        ]

    learner.select_actions = select_actions  # type: ignore[method-assign]
    rows = run_episode(env, learner, 10, reset_seed=0)
    first, second = rows
    assert first["layout"] == 2 and first["success"] == 1 and first["n_case"] == 4
    assert first["n_case_stale"] == (4 if stale else 0)
    assert first["n_case_received"] == (4 if received else 0)
    # agent 1 (source 1 is its own): a case made by agent 0 is received, one of its own is not
    assert second["n_case_received"] == (0 if received else second["n_case"])
    assert (first["stale_cases_held"], first["received_cases_held"]) == (1, 2)


@pytest.mark.parametrize("budget", [None, 2])
def test_rows_say_what_retain_did_with_the_received_cases_and_their_trust(
    budget: int | None,
) -> None:
    """Agent 0 walks 4 steps right to the target and broadcasts its path, steps to go 4 … 1
    (under a budget of 2: the last two); agent 1 walks into the wall and fails. Episode 0: the
    received cases enter agent 1's base as new problems. Episode 1 on the same layout brings
    the same cases: not stored, their problems are stored with as few steps. Then agent 1's
    copies are purged and planted again with 9 steps to go, so that episode 2's copies replace
    them. Trust: received cases at t_init; agent 0's own cases decay by δ⁰ after each success
    that reused none of them."""
    env, learner = _hand_run(
        TWO_ON_THE_FLOOR,
        **{"channel.case_budget": budget, "cbr.t_init": 0.6, "cbr.delta_zero": 0.05},
    )
    _script(learner, Action.RIGHT)
    delivered = 4 if budget is None else budget
    first, second = run_episode(env, learner, 0, reset_seed=0)
    assert (first["success"], second["success"]) == (1, 0)
    assert (first["cases_received"], first["received_added"], first["received_replaced"]) == (
        0,
        0,
        0,
    )
    assert (second["cases_received"], second["received_added"]) == (delivered, delivered)
    assert second["received_replaced"] == 0 and second["received_cases_held"] == delivered
    assert (first["own_cases_trust"], first["received_cases_trust"]) == (0.6, 0.0)
    assert (second["own_cases_trust"], second["received_cases_trust"]) == (0.0, 0.6)  # no own case

    first, second = run_episode(env, learner, 1, reset_seed=0)
    assert (second["cases_received"], second["received_added"]) == (delivered, 0)
    assert second["received_replaced"] == 0
    assert first["own_cases_trust"] == pytest.approx(0.55)  # 0.6 − δ⁰

    base = learner.memory.case_bases[1]  # type: ignore[attr-defined]
    copies = base.cases()
    for _ in range(20):  # failures without δ⁰ purge them below θ_min …
        base.revise([c.problem for c in copies], False)
    assert base.retain([]).tolist() == [] and len(base) == 0
    base.retain([dataclasses.replace(c, steps_to_go=9) for c in copies])  # … back, 9 steps away
    first, second = run_episode(env, learner, 2, reset_seed=0)
    assert (second["cases_received"], second["received_added"]) == (delivered, 0)
    assert second["received_replaced"] == delivered
    assert second["received_cases_trust"] == 0.6  # a replaced case's trust restarts at t_init
