"""``cbr.on_collision`` where the parts meet (beyond the paper): on a hand-drawn layout, a case
planted at the agent's start points into an obstacle. Under ``keep`` (the paper's algorithm)
the agent stays, sees the same view, retrieves the same case and collides again, the whole
episode; under ``distrust`` its next action comes from elsewhere — the nearest other case
within ε_d, or the DQN — and the case ends the episode less trusted than Eq. 6 would leave it."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from d2cbrl.cbr import Case, CaseBase, make_problem
from d2cbrl.config import TrainConfig
from d2cbrl.env import ShiftGrid, shift_grid_arguments
from d2cbrl.env.core import Action
from d2cbrl.env.layouts import Layout
from d2cbrl.learners import Branch, Choice, Learner, make_learner
from d2cbrl.observers import Observer
from d2cbrl.runs import run_streams
from d2cbrl.steps import StepOutcome
from d2cbrl.training import run_episode
from tiny_configs import tiny

# The agent starts left of an obstacle; the way round it is below: down, right ×4, up.
WALL = """
    . . . . .
    . . . . .
    0 # . . T
    . . . . .
    . . . . .
"""
AROUND = [Action.DOWN, Action.RIGHT, Action.RIGHT, Action.RIGHT, Action.RIGHT, Action.UP]
MAX_STEPS = 20
DELTAS = {"cbr.delta_plus": 0.2, "cbr.delta_minus": 0.3, "cbr.delta_zero": 0.05}


class Fixed:
    """A shift schedule that never shifts."""

    def __init__(self, layout: Layout) -> None:
        self._layout = layout

    def layout(self, index: int, spec: object) -> Layout:
        return self._layout


class Choices(Observer):
    """The choice of agent 0 at every step."""

    def __init__(self) -> None:
        self.seen: list[Choice] = []

    def step_taken(self, env: object, outcome: StepOutcome) -> None:
        choice = outcome.choices[0]
        assert choice is not None
        self.seen.append(choice)


def _setup(algo: str, on_collision: str, coords: bool) -> tuple[ShiftGrid, Learner, bytes]:
    """The WALL world, a learner that never explores and whose DQN walks AROUND, and the
    problem of the agent's start."""
    layout = Layout.from_ascii(WALL)
    config = TrainConfig().replace(
        **{
            "algo": algo,
            "env.grid_size": layout.grid_size,
            "env.n_agents": 1,
            "env.view_size": 5,
            "env.n_obstacles": 1,
            "env.max_steps": MAX_STEPS,
            "env.global_coords": coords,
            "dqn.learning_starts": 1000,
            "exploration.epsilon_case": 0.0,
            "exploration.epsilon_dqn": 0.0,
            "exploration.floor": 0.0,
            "cbr.on_collision": on_collision,
            **DELTAS,
        }
    )
    env = ShiftGrid(**{**shift_grid_arguments(config.env), "shift_schedule": Fixed(layout)})
    learner = make_learner(config, run_streams(0)[1])
    route = itertools.chain(AROUND, itertools.repeat(Action.LEFT))  # then along the wall
    learner.dqn.greedy_actions = lambda views, positions: np.array([next(route)])  # type: ignore[method-assign]
    obs, _ = env.reset(seed=0)
    start = obs[env.possible_agents[0]]
    problem = make_problem(start["view"], start["position"] if coords else None)
    return env, learner, problem


def _base(learner: Learner) -> CaseBase:
    memory = learner.memory
    return memory.case_base if hasattr(memory, "case_base") else memory.case_bases[0]  # type: ignore[attr-defined]


def _plant(learner: Learner, problem: bytes, action: Action) -> None:
    case = Case(problem=problem, action=int(action), trust=0.5, steps_to_go=1, source=0, episode=0)
    _base(learner).retain([case])  # steps_to_go 1: the agent's own trajectory never replaces it


@pytest.mark.parametrize("coords", [True, False], ids=["exact", "nearest"])
@pytest.mark.parametrize("algo", ["dqn_sh_cbr", "d2cbrl"])
def test_keep_loops_on_the_stale_case_and_distrust_breaks_the_loop(algo: str, coords: bool) -> None:
    env, learner, start = _setup(algo, "keep", coords)
    _plant(learner, start, Action.RIGHT)  # into the obstacle
    (row,) = run_episode(env, learner, 0, reset_seed=0)
    assert (row["success"], row["length"]) == (0, MAX_STEPS)
    assert row["n_case"] == row["case_collisions"] == MAX_STEPS  # the loop, every step
    assert _base(learner).get(start).trust == pytest.approx(0.5 - 0.3)  # type: ignore[union-attr]
    assert learner.distrusted == [set()]  # keep distrusts nothing

    env, learner, start = _setup(algo, "distrust", coords)
    _plant(learner, start, Action.RIGHT)
    choices = Choices()
    (row,) = run_episode(env, learner, 0, reset_seed=0, observers=[choices])
    first, second = choices.seen[:2]
    assert (first.branch, first.action) == (Branch.CASE, Action.RIGHT)
    assert (second.branch, second.action) == (Branch.DQN, Action.DOWN)  # the same view, no case
    assert (row["success"], row["length"]) == (1, 1 + len(AROUND))
    assert row["n_case"] == row["case_collisions"] == 1
    # Reused in a successful episode, Eq. 6 gives +δ⁺ (0.7); distrusted, it loses δ⁻.
    assert _base(learner).get(start).trust == pytest.approx(0.5 - 0.3)  # type: ignore[union-attr]
    assert learner.distrusted == [{start}]


@pytest.mark.parametrize("coords", [True, False], ids=["exact", "nearest"])
def test_distrust_falls_through_to_the_next_case_within_epsilon_d_without_coordinates(
    coords: bool,
) -> None:
    env, learner, start = _setup("d2cbrl", "distrust", coords)
    near = bytearray(start)
    near[0] ^= 1  # one view cell differs: distance 1 < ε_d
    _plant(learner, start, Action.RIGHT)
    _plant(learner, bytes(near), Action.DOWN)
    choices = Choices()
    run_episode(env, learner, 0, reset_seed=0, observers=[choices])
    second = choices.seen[1]
    # Nearest retrieval: the next case within ε_d; exact retrieval: no other case matches.
    assert second.branch == (Branch.DQN if coords else Branch.CASE)
    assert second.action == Action.DOWN
    assert learner.distrusted[0] == {start}  # the near case did not collide


def test_keep_changes_no_run_id_and_distrust_enters_it() -> None:
    assert tiny("d2cbrl").run_id() == "851ad8ba2698"  # published before the field existed
    assert tiny("d2cbrl", **{"cbr.on_collision": "distrust"}).run_id() != "851ad8ba2698"
    with pytest.raises(ValueError, match=r"cbr\.on_collision"):
        tiny("d2cbrl", **{"cbr.on_collision": "forget"})
