"""The egocentric view: content, orientation, the outside-grid channel, vanishing agents."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from d2cbrl.env import Action, ShiftGrid, ViewChannel

MakeEnv = Callable[..., Any]


def reference_view(env: ShiftGrid, agent: str) -> np.ndarray:
    """The view by its definition, cell by cell: view[c, i, j] shows (row−p+i, col−p+j)."""
    size, pad, grid = env.view_size, env.view_size // 2, env.grid_size
    index = env.possible_agents.index(agent)
    row, col = env._positions[index]
    others = {
        tuple(env._positions[i]) for i in range(env.n_agents) if i != index and env._on_grid[i]
    }
    view = np.zeros((4, size, size), dtype=np.uint8)
    for i in range(size):
        for j in range(size):
            cell = (row - pad + i, col - pad + j)
            if not (0 <= cell[0] < grid and 0 <= cell[1] < grid):
                view[ViewChannel.OUTSIDE, i, j] = 1
                continue
            view[ViewChannel.OBSTACLE, i, j] = env.layout.obstacles[cell]
            view[ViewChannel.TARGET, i, j] = cell == env.layout.target
            view[ViewChannel.AGENTS, i, j] = cell in others
    return view


def test_view_orientation_rows_down_columns_right(make_env: MakeEnv) -> None:
    _, observations, _ = make_env(
        """
        . . . . . . .
        . . . # . . .
        . . . . . . .
        . . . 0 # . .
        . . . . . . .
        . . T . . . 1
        . . . . . . .
        """,
        view_size=5,
    )
    view = observations["agent_0"]["view"]
    expected_obstacles = np.zeros((5, 5), dtype=np.uint8)
    expected_obstacles[0, 2] = 1  # two rows up: cell (1, 3)
    expected_obstacles[2, 3] = 1  # one column right: cell (3, 4)
    np.testing.assert_array_equal(view[ViewChannel.OBSTACLE], expected_obstacles)
    expected_target = np.zeros((5, 5), dtype=np.uint8)
    expected_target[4, 1] = 1  # two rows down, one column left: cell (5, 2)
    np.testing.assert_array_equal(view[ViewChannel.TARGET], expected_target)
    assert view[ViewChannel.AGENTS].sum() == 0  # agent_1 at (5, 6) is 3 columns away
    assert view[ViewChannel.OUTSIDE].sum() == 0


def test_outside_grid_cells_have_only_the_outside_channel(make_env: MakeEnv) -> None:
    _, observations, _ = make_env(
        """
        0 . # .
        . . . .
        # . . .
        . . . T
        """,
        view_size=5,
    )
    view = observations["agent_0"]["view"]  # the agent sits in the top-left corner
    outside = np.zeros((5, 5), dtype=bool)
    outside[:2, :] = True
    outside[:, :2] = True
    np.testing.assert_array_equal(view[ViewChannel.OUTSIDE], outside)
    assert not view[:3][:, outside].any()
    assert view[ViewChannel.OBSTACLE, 2, 4] == 1 and view[ViewChannel.OBSTACLE, 4, 2] == 1
    assert view[ViewChannel.OBSTACLE].sum() == 2


def test_other_agents_appear_and_terminated_agents_vanish(make_env: MakeEnv) -> None:
    env, observations, _ = make_env(
        """
        . . . .
        . 0 1 T
        . . . .
        . . . .
        """
    )
    assert observations["agent_0"]["view"][ViewChannel.AGENTS].tolist() == [
        [0, 0, 0],
        [0, 0, 1],
        [0, 0, 0],
    ]
    assert observations["agent_1"]["view"][ViewChannel.AGENTS, 1, 0] == 1
    observations, _, terminations, _, _ = env.step(
        {"agent_0": Action.DOWN, "agent_1": Action.RIGHT}
    )
    assert terminations["agent_1"]
    # In the very step agent_1 reached the target, it left the grid: nobody sees it.
    assert observations["agent_0"]["view"][ViewChannel.AGENTS].sum() == 0
    assert observations["agent_1"]["view"][ViewChannel.AGENTS].sum() == 0
    observations, *_ = env.step({"agent_0": Action.UP})
    assert observations["agent_0"]["view"][ViewChannel.AGENTS].sum() == 0


def test_view_matches_its_definition_along_random_episodes() -> None:
    rng = np.random.default_rng(7)
    for config in [
        {"grid_size": 6, "n_agents": 4, "view_size": 5, "n_obstacles": 8},
        {"grid_size": 4, "n_agents": 3, "view_size": 7, "n_obstacles": 3},
        {"grid_size": 9, "n_agents": 2, "view_size": 1, "n_obstacles": 10},
    ]:
        env = ShiftGrid(**config, max_steps=25, shift_every=1, global_coords=True)
        env.reset(seed=3)
        for _ in range(4):
            observations, _ = env.reset()
            while True:
                for agent in env.agents:
                    np.testing.assert_array_equal(
                        observations[agent]["view"], reference_view(env, agent)
                    )
                    assert tuple(observations[agent]["position"]) == tuple(
                        env._positions[env.possible_agents.index(agent)]
                    )
                if not env.agents:
                    break
                actions = {agent: int(rng.integers(4)) for agent in env.agents}
                observations, *_ = env.step(actions)


def test_views_and_positions_have_the_declared_dtypes() -> None:
    env = ShiftGrid(grid_size=10, n_agents=2, view_size=5, global_coords=True)
    observations, _ = env.reset(seed=0)
    assert observations["agent_0"]["view"].dtype == np.uint8
    assert observations["agent_0"]["view"].shape == (4, 5, 5)
    assert observations["agent_0"]["position"].dtype == np.int64
    assert set(observations["agent_0"]) == {"view", "position"}
    assert set(ShiftGrid(grid_size=10).reset(seed=0)[0]["agent_0"]) == {"view"}
