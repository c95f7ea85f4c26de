"""The environment protocol: ShiftGrid keeps it, and its checks catch a world that does not."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from gymnasium import spaces

from d2cbrl.env import EnvSpec, EpisodicGridEnv, ShiftGrid, env_spec, protocol_test


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"grid_size": 10, "n_agents": 3, "view_size": 5}, EnvSpec(3, (4, 5, 5), 4, None)),
        ({"grid_size": 12, "global_coords": True}, EnvSpec(2, (4, 9, 9), 4, (11, 11))),
    ],
)
def test_shift_grid_spec_is_read_from_its_spaces(kwargs: dict[str, Any], expected: EnvSpec) -> None:
    env = ShiftGrid(n_obstacles=5, **kwargs)
    assert isinstance(env, EpisodicGridEnv)
    assert env_spec(env) == expected
    assert expected.view_bytes == 4 * expected.view_size**2


@pytest.mark.parametrize("global_coords", [False, True])
def test_shift_grid_keeps_the_protocol(global_coords: bool) -> None:
    env = ShiftGrid(
        grid_size=6,
        n_agents=3,
        view_size=5,
        n_obstacles=4,
        shift_every=2,
        max_steps=25,
        global_coords=global_coords,
    )
    protocol_test(env, seed=3, episodes=5, steps=25)


class _Drifting(ShiftGrid):
    """A world whose layout depends on how many resets it has seen, not on (seed, episode)."""

    resets = 0

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        self.resets += 1
        return super().reset(seed=self.resets if seed is not None else None, options=options)


def test_protocol_test_catches_a_layout_that_is_not_a_function_of_seed_and_episode() -> None:
    env = _Drifting(grid_size=6, n_agents=2, view_size=5, n_obstacles=4, max_steps=10)
    with pytest.raises(AssertionError, match="episode 1"):
        protocol_test(env, seed=0, episodes=2, steps=3)


class _FiveActions(ShiftGrid):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.action_spaces = {a: spaces.Discrete(5) for a in self.possible_agents}


def test_env_spec_reads_the_action_count_from_the_space() -> None:
    env = _FiveActions(grid_size=6, n_agents=2, view_size=5, n_obstacles=4)
    assert env_spec(env).n_actions == 5


@pytest.mark.parametrize(
    ("observation", "match"),
    [
        (spaces.Box(0, 1, (4, 5, 5), np.uint8), "Dict with a 'view'"),
        (spaces.Dict({"view": spaces.Box(0, 1, (4, 5, 5), np.float32)}), "uint8"),
        (spaces.Dict({"view": spaces.Box(0, 1, (4, 4, 4), np.uint8)}), "F odd"),
        (spaces.Dict({"view": spaces.Box(0, 1, (4, 5, 3), np.uint8)}), r"\(C, F, F\)"),
        (
            spaces.Dict(
                {"view": spaces.Box(0, 1, (4, 5, 5), np.uint8), "goal": spaces.Discrete(3)}
            ),
            "goal",
        ),
    ],
)
def test_env_spec_rejects_spaces_outside_the_protocol(
    observation: spaces.Space[Any], match: str
) -> None:
    env = ShiftGrid(grid_size=6, n_agents=2, view_size=5, n_obstacles=4)
    env.observation_spaces = dict.fromkeys(env.possible_agents, observation)
    with pytest.raises(ValueError, match=match):
        env_spec(env)
