"""One test per world rule, on hand-drawn layouts (Section VI-A dynamics and rewards)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from d2cbrl.env import Action, ViewChannel
from d2cbrl.env.core import COLLISION_REWARD, STEP_REWARD, TARGET_REWARD

MakeEnv = Callable[..., Any]  # the conftest fixture

OPEN = """
    . . . . .
    . . . . .
    . . 0 . .
    . . . . .
    . . . . T
"""


@pytest.mark.parametrize(
    ("action", "expected"),
    [(Action.UP, (1, 2)), (Action.DOWN, (3, 2)), (Action.LEFT, (2, 1)), (Action.RIGHT, (2, 3))],
)
def test_each_action_moves_one_cell_in_its_direction(
    make_env: MakeEnv, action: Action, expected: tuple[int, int]
) -> None:
    env, _, _ = make_env(OPEN, global_coords=True)
    observations, rewards, terminations, _, infos = env.step({"agent_0": action})
    assert infos["agent_0"]["position"] == expected
    assert observations["agent_0"]["position"].tolist() == list(expected)
    assert rewards["agent_0"] == STEP_REWARD == -1.0
    assert not terminations["agent_0"]
    assert not infos["agent_0"]["collision"]


@pytest.mark.parametrize(
    ("action_0", "action_1"), [(Action.UP, Action.DOWN), (Action.LEFT, Action.RIGHT)]
)
def test_moving_off_the_grid_stays_put_without_penalty(
    make_env: MakeEnv, action_0: Action, action_1: Action
) -> None:
    env, _, _ = make_env("""
        0 . .
        . T .
        . . 1
    """)
    _, rewards, _, _, infos = env.step({"agent_0": action_0, "agent_1": action_1})
    assert infos["agent_0"]["position"] == (0, 0)
    assert infos["agent_1"]["position"] == (2, 2)
    assert rewards == {"agent_0": -1.0, "agent_1": -1.0}
    assert not infos["agent_0"]["collision"] and not infos["agent_1"]["collision"]


def test_moving_into_an_obstacle_stays_put_with_the_collision_penalty(
    make_env: MakeEnv,
) -> None:
    env, _, _ = make_env("""
        . # .
        . 0 .
        . . T
    """)
    _, rewards, terminations, _, infos = env.step({"agent_0": Action.UP})
    assert infos["agent_0"]["position"] == (1, 1)
    assert infos["agent_0"]["collision"] is True
    assert rewards["agent_0"] == STEP_REWARD + COLLISION_REWARD == -51.0
    assert not terminations["agent_0"]
    # The collision flag belongs to that step only.
    _, rewards, _, _, infos = env.step({"agent_0": Action.LEFT})
    assert infos["agent_0"]["collision"] is False
    assert rewards["agent_0"] == -1.0


def test_reaching_the_target_pays_and_terminates_and_the_agent_leaves(make_env: MakeEnv) -> None:
    env, _, _ = make_env("""
        0 T .
        . . .
        1 . .
    """)
    observations, rewards, terminations, truncations, infos = env.step(
        {"agent_0": Action.RIGHT, "agent_1": Action.UP}
    )
    assert rewards["agent_0"] == STEP_REWARD + TARGET_REWARD == 49.0
    assert terminations == {"agent_0": True, "agent_1": False}
    assert truncations == {"agent_0": False, "agent_1": False}
    assert infos["agent_0"]["reached_target"] is True and infos["agent_0"]["position"] == (0, 1)
    assert infos["agent_1"]["reached_target"] is False
    assert set(observations) == {"agent_0", "agent_1"}  # the final observation is returned
    assert env.agents == ["agent_1"]
    with pytest.raises(ValueError, match="agent_0"):
        env.step({"agent_0": Action.UP, "agent_1": Action.UP})
    observations, rewards, *_ = env.step({"agent_1": Action.UP})
    assert set(observations) == set(rewards) == {"agent_1"}


def test_episode_ends_when_every_agent_reached_the_target(make_env: MakeEnv) -> None:
    env, _, _ = make_env("""
        0 T 1
        . . .
        . . .
    """)
    _, _, terminations, truncations, _ = env.step({"agent_0": Action.RIGHT, "agent_1": Action.LEFT})
    assert terminations == {"agent_0": True, "agent_1": True}
    assert not any(truncations.values())
    assert env.agents == []
    with pytest.raises(ValueError, match="episode ended"):
        env.step({})


def test_agents_move_simultaneously_from_the_cells_held_before_the_step(
    make_env: MakeEnv,
) -> None:
    env, _, _ = make_env("""
        . . . .
        0 1 . .
        . . . .
        . . . T
    """)
    # A swap and a follow-the-leader move both need every move judged on the old cells.
    _, _, _, _, infos = env.step({"agent_0": Action.RIGHT, "agent_1": Action.LEFT})
    assert (infos["agent_0"]["position"], infos["agent_1"]["position"]) == ((1, 1), (1, 0))
    _, _, _, _, infos = env.step({"agent_0": Action.RIGHT, "agent_1": Action.RIGHT})
    assert (infos["agent_0"]["position"], infos["agent_1"]["position"]) == ((1, 2), (1, 1))


def test_agents_may_share_a_cell_and_see_each_other_there(make_env: MakeEnv) -> None:
    env, observations, _ = make_env("""
        . . . .
        0 . 1 .
        . . . .
        . . . T
    """)
    assert observations["agent_0"]["view"][ViewChannel.AGENTS, 1, 1] == 0  # not itself
    observations, rewards, _, _, infos = env.step({"agent_0": Action.RIGHT, "agent_1": Action.LEFT})
    assert infos["agent_0"]["position"] == infos["agent_1"]["position"] == (1, 1)
    assert rewards == {"agent_0": -1.0, "agent_1": -1.0}
    assert not infos["agent_0"]["collision"] and not infos["agent_1"]["collision"]
    for agent in ("agent_0", "agent_1"):
        assert observations[agent]["view"][ViewChannel.AGENTS, 1, 1] == 1  # the cell-mate
    observations, *_ = env.step({"agent_0": Action.UP, "agent_1": Action.DOWN})
    assert observations["agent_0"]["view"][ViewChannel.AGENTS, 1, 1] == 0


def test_truncation_after_max_steps(make_env: MakeEnv) -> None:
    env, _, _ = make_env(
        """
        0 . .
        . . .
        1 . T
        """,
        max_steps=3,
    )
    for step in range(1, 3):
        _, _, terminations, truncations, _ = env.step({"agent_0": Action.UP, "agent_1": Action.UP})
        assert env.step_count == step
        assert not any(truncations.values()) and not any(terminations.values())
        assert env.agents == ["agent_0", "agent_1"]
    _, _, terminations, truncations, _ = env.step({"agent_0": Action.UP, "agent_1": Action.UP})
    assert truncations == {"agent_0": True, "agent_1": True}
    assert terminations == {"agent_0": False, "agent_1": False}
    assert env.agents == []
    with pytest.raises(ValueError, match="episode ended"):
        env.step({"agent_0": Action.UP, "agent_1": Action.UP})


def test_reaching_the_target_on_the_last_step_terminates_not_truncates(
    make_env: MakeEnv,
) -> None:
    env, _, _ = make_env(
        """
        0 T .
        . . .
        1 . .
        """,
        max_steps=1,
    )
    _, rewards, terminations, truncations, _ = env.step(
        {"agent_0": Action.RIGHT, "agent_1": Action.UP}
    )
    assert terminations == {"agent_0": True, "agent_1": False}
    assert truncations == {"agent_0": False, "agent_1": True}
    assert rewards["agent_0"] == 49.0
    assert env.agents == []


def test_info_reports_the_bfs_shortest_path_from_each_start(make_env: MakeEnv) -> None:
    # agent_0 must go around the wall: down 3, right 2, up 3 = 8; agent_1 is next to the target.
    _, _, infos = make_env("""
        0 # T .
        . # 1 .
        . # . .
        . . . .
    """)
    assert infos["agent_0"]["shortest_path"] == 8
    assert infos["agent_1"]["shortest_path"] == 1
    assert infos["agent_0"] == {
        "position": (0, 0),
        "layout": -1,
        "shortest_path": 8,
        "collision": False,
        "reached_target": False,
    }


def test_shortest_path_is_achievable_by_walking_it(make_env: MakeEnv) -> None:
    env, _, infos = make_env("""
        0 # T .
        . # . .
        . # . .
        . . . .
    """)
    path = [Action.DOWN] * 3 + [Action.RIGHT] * 2 + [Action.UP] * 3
    assert len(path) == infos["agent_0"]["shortest_path"]
    returns = 0.0
    for action in path:
        _, rewards, terminations, *_ = env.step({"agent_0": action})
        returns += rewards["agent_0"]
    assert terminations["agent_0"]
    assert returns == -len(path) + 50
