"""Every bad input raises ValueError naming the problem, before any state changes."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from d2cbrl.env import Action, Layout, ShiftGrid


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"grid_size": 1}, "grid_size"),
        ({"grid_size": 2.5}, "grid_size"),
        ({"grid_size": True}, "grid_size"),
        ({"grid_size": "30"}, "grid_size"),
        ({"n_agents": 0}, "n_agents"),
        ({"view_size": 8}, "view_size must be odd"),
        ({"view_size": 0}, "view_size"),
        ({"view_size": -3}, "view_size"),
        ({"grid_size": 5, "view_size": 11, "n_obstacles": 0}, r"view_size must be <= 2\*grid_size"),
        ({"n_obstacles": -1}, "n_obstacles"),
        (
            {"grid_size": 3, "n_agents": 2, "n_obstacles": 7, "view_size": 3},
            "n_obstacles=7 exceeds",
        ),
        (
            {"grid_size": 2, "n_agents": 4, "n_obstacles": 0, "view_size": 3},
            "n_obstacles=0 exceeds",
        ),
        ({"shift_every": 0}, "shift_every"),
        ({"max_steps": 0}, "max_steps"),
        ({"max_steps": 10.0}, "max_steps"),
        ({"global_coords": 1}, "global_coords"),
        ({"render_mode": "human"}, "render_mode"),
        ({"shift_schedule": object()}, "shift_schedule"),
    ],
)
def test_impossible_configurations_are_rejected(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ShiftGrid(**kwargs)


def test_the_largest_sensible_view_and_densest_grid_are_accepted() -> None:
    env = ShiftGrid(grid_size=4, n_agents=1, view_size=7, n_obstacles=0)
    observations, _ = env.reset(seed=0)
    assert observations["agent_0"]["view"].shape == (4, 7, 7)
    # Every cell but the start and the target is an obstacle: legal when they are adjacent.
    ShiftGrid(grid_size=2, n_agents=1, view_size=3, n_obstacles=2)


def fresh_pair() -> tuple[ShiftGrid, ShiftGrid]:
    """Two identical envs after the same reset and one step."""
    pair = []
    for _ in range(2):
        env = ShiftGrid(grid_size=6, n_agents=3, view_size=3, n_obstacles=4, global_coords=True)
        env.reset(seed=1)
        env.step({"agent_0": 0, "agent_1": 1, "agent_2": 2})
        pair.append(env)
    return pair[0], pair[1]


def assert_same_future(env: ShiftGrid, twin: ShiftGrid) -> None:
    """The env that saw a rejected call behaves exactly as its untouched twin."""
    assert env.step_count == twin.step_count and env.agents == twin.agents
    actions = dict.fromkeys(twin.agents, Action.RIGHT)
    out, twin_out = env.step(actions), twin.step(actions)
    assert out[1:] == twin_out[1:]
    for agent in out[0]:
        np.testing.assert_array_equal(out[0][agent]["view"], twin_out[0][agent]["view"])


WALLED_IN = """
    0 # . . . .
    # . . . . .
    . . . . . .
    . . . 1 . .
    . . . . 2 .
    . . . . . T
"""
GOOD = {"agent_0": 0, "agent_1": 1, "agent_2": 3}


@pytest.mark.parametrize(
    ("actions", "message"),
    [
        ({**GOOD, "agent_9": 0}, "unknown agent id 'agent_9'"),
        ({**GOOD, "bogus": 0}, "unknown agent id 'bogus'"),
        ({"agent_0": 0, "agent_1": 1}, "missing action for active agent 'agent_2'"),
        ({}, "missing action"),
        ({**GOOD, "agent_1": 1.0}, "action for 'agent_1' must be an int"),
        ({**GOOD, "agent_1": True}, "must be an int"),
        ({**GOOD, "agent_1": np.bool_(True)}, "must be an int"),
        ({**GOOD, "agent_1": "1"}, "must be an int"),
        ({**GOOD, "agent_1": None}, "must be an int"),
        ({**GOOD, "agent_1": np.float32(1)}, "must be an int"),
        ({**GOOD, "agent_1": np.array([1])}, "must be an int"),
        ({**GOOD, "agent_1": np.array(1)}, "must be an int"),
        ({**GOOD, "agent_1": [1]}, "must be an int"),
        ({**GOOD, "agent_1": -1}, r"must be in \[0, 4\), got -1"),
        ({**GOOD, "agent_1": 4}, r"must be in \[0, 4\), got 4"),
        ({**GOOD, "agent_2": np.int64(7)}, "got 7"),
    ],
)
def test_bad_actions_are_rejected_without_changing_state(actions: Any, message: str) -> None:
    env, twin = fresh_pair()
    with pytest.raises(ValueError, match=message):
        env.step(actions)
    assert_same_future(env, twin)


def test_actions_that_are_not_a_dict_are_rejected() -> None:
    env, twin = fresh_pair()
    with pytest.raises(ValueError, match="actions must be a dict"):
        env.step([0, 1, 3])  # type: ignore[arg-type]
    assert_same_future(env, twin)


@pytest.mark.parametrize("action", [np.int32(1), np.int64(2), np.uint8(3), Action.UP, 0])
def test_numpy_integer_scalars_and_actions_are_valid(action: Any) -> None:
    env, _ = fresh_pair()
    _, rewards, *_ = env.step(dict.fromkeys(env.agents, action))
    assert set(rewards) == set(env.possible_agents)


def test_action_for_a_terminated_agent_is_rejected_without_changing_state(make_env: Any) -> None:
    picture = """
        0 T .
        . . .
        . . 1
    """
    env, _, _ = make_env(picture)
    twin, _, _ = make_env(picture)
    for e in (env, twin):
        e.step({"agent_0": Action.RIGHT, "agent_1": Action.UP})
    with pytest.raises(ValueError, match="'agent_0', which is no longer active"):
        env.step({"agent_0": Action.UP, "agent_1": Action.UP})
    out, twin_out = env.step({"agent_1": Action.UP}), twin.step({"agent_1": Action.UP})
    assert out[1:] == twin_out[1:]


def test_step_before_reset_is_rejected() -> None:
    env = ShiftGrid(grid_size=5, view_size=3, n_obstacles=2, render_mode="ansi")
    with pytest.raises(ValueError, match="before reset"):
        env.step({"agent_0": 0, "agent_1": 0})
    with pytest.raises(ValueError, match="before reset"):
        env.render()
    with pytest.raises(ValueError, match="before reset"):
        _ = env.layout


def test_step_after_the_episode_ended_is_rejected() -> None:
    env = ShiftGrid(grid_size=5, n_agents=1, view_size=3, n_obstacles=2, max_steps=1)
    env.reset(seed=0)
    env.step({"agent_0": 0})
    with pytest.raises(ValueError, match="episode ended"):
        env.step({"agent_0": 0})
    assert env.step_count == 1


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"seed": "0"}, "seed"),
        ({"seed": True}, "seed"),
        ({"options": "episode"}, "options must be a dict"),
        ({"options": {"episode": -1}}, r'options\["episode"\] must be >= 0'),
        ({"options": {"episode": 1.5}}, r'options\["episode"\] must be an int'),
        ({"options": {"episode": True}}, r'options\["episode"\] must be an int'),
        ({"options": {"layout": "grid"}}, r'options\["layout"\] must be a Layout'),
        (
            {"options": {"layout": Layout.from_ascii("0 T .\n. . .\n. . .")}},
            r"is 3² but grid_size=6",
        ),
        (
            {"options": {"layout": Layout.from_ascii("0 T . . . .\n" + ". . . . . .\n" * 5)}},
            "has 1 starts but n_agents=3",
        ),
        ({"options": {"layout": Layout.from_ascii(WALLED_IN)}}, "no path to the target"),
    ],
)
def test_bad_reset_arguments_are_rejected_without_changing_state(
    kwargs: dict[str, Any], message: str
) -> None:
    env, twin = fresh_pair()
    with pytest.raises(ValueError, match=message):
        env.reset(**kwargs)
    assert env.episode == twin.episode == 0 and env.layout == twin.layout
    assert_same_future(env, twin)


def test_unknown_reset_options_are_ignored_as_in_gymnasium() -> None:
    env = ShiftGrid(grid_size=6, n_agents=2, view_size=3, n_obstacles=4)
    env.reset(seed=3, options={"options": 1})
    assert env.episode == 0 and env.run_seed == 3


def test_render_without_a_mode_returns_none() -> None:
    env = ShiftGrid(grid_size=5, view_size=3, n_obstacles=2)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
