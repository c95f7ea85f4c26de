"""Returned arrays are fresh: never shared between steps, agents, or with the env's state."""

from __future__ import annotations

from itertools import combinations
from typing import Any

import numpy as np
import pytest

from d2cbrl.env import ShiftGrid

CONFIG: dict[str, Any] = {
    "grid_size": 7,
    "n_agents": 3,
    "view_size": 5,
    "n_obstacles": 6,
    "max_steps": 20,
    "global_coords": True,
}


def arrays(observations: dict[str, Any]) -> list[np.ndarray]:
    return [value for obs in observations.values() for value in obs.values()]


def test_arrays_never_share_memory_across_steps_or_agents() -> None:
    env = ShiftGrid(**CONFIG)
    observations, _ = env.reset(seed=0)
    returned = arrays(observations)
    internals = [env._padded, env._positions, env.layout.obstacles, env.layout.starts]
    while env.agents:
        observations, *_ = env.step(dict.fromkeys(env.agents, 1))
        returned += arrays(observations)
    for a, b in combinations(returned + internals, 2):
        assert not np.shares_memory(a, b)


def test_scribbling_on_returned_values_does_not_change_the_future() -> None:
    env, twin = ShiftGrid(**CONFIG), ShiftGrid(**CONFIG)
    observations, infos = env.reset(seed=4)
    twin.reset(seed=4)
    rng = np.random.default_rng(0)
    while env.agents:
        for value in arrays(observations):
            value[...] = 1  # a learner writing into its observation in place
        for info in infos.values():
            info["position"] = (-1, -1)
        actions = {a: int(rng.integers(4)) for a in env.agents}
        observations, rewards, terms, truncs, infos = env.step(actions)
        twin_out = twin.step(actions)
        assert (rewards, terms, truncs, infos) == twin_out[1:]
        for agent, obs in observations.items():
            for key in obs:
                np.testing.assert_array_equal(obs[key], twin_out[0][agent][key])


def test_layout_arrays_are_read_only() -> None:
    env = ShiftGrid(**CONFIG)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="read-only"):
        env.layout.obstacles[0, 0] = True
    with pytest.raises(ValueError, match="read-only"):
        env.layout.starts[0, 0] = 0
