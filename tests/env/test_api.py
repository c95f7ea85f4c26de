"""PettingZoo's own compliance tests on ShiftGrid, for several sizes and agent counts."""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pettingzoo
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, render_test, seed_test
from pettingzoo.utils.conversions import parallel_to_aec

from d2cbrl.env import ShiftGrid

CONFIGS: list[dict[str, Any]] = [
    {"grid_size": 5, "n_agents": 1, "view_size": 3, "n_obstacles": 3, "max_steps": 40},
    {
        "grid_size": 10,
        "n_agents": 4,
        "view_size": 5,
        "n_obstacles": 10,
        "max_steps": 60,
        "global_coords": True,
    },
    {"grid_size": 30, "n_agents": 2, "max_steps": 80},  # the paper's sizes
    {
        "grid_size": 3,
        "n_agents": 3,
        "view_size": 5,
        "n_obstacles": 2,
        "shift_every": 1,
        "max_steps": 30,
        "global_coords": True,
    },
    {"grid_size": 8, "n_agents": 8, "view_size": 15, "n_obstacles": 6, "max_steps": 50},
]
IDS = [f"G{c['grid_size']}-N{c['n_agents']}-coords{c.get('global_coords', False)}" for c in CONFIGS]


@contextmanager
def contract_warnings_fail() -> Iterator[None]:
    """Turn PettingZoo's warnings into errors, except its advice against Dict observations.

    Some contract violations (an agent that got no observation, a dead agent that got a
    reward) are only warnings in PettingZoo's tests; here they fail.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message="Observation is not a NumPy array")
        warnings.filterwarnings("ignore", message="Observation space for each agent probably")
        yield


@pytest.mark.parametrize("config", CONFIGS, ids=IDS)
def test_parallel_api(config: dict[str, Any]) -> None:
    with contract_warnings_fail():
        parallel_api_test(ShiftGrid(**config), num_cycles=200)


# PettingZoo < 1.25's api_test reads a Dict observation as {"observation", "action_mask"}
# (KeyError 'observation'); that is the version the pogema extra's stack pins (1.24.3).
OLD_AEC_CHECK = tuple(int(v) for v in pettingzoo.__version__.split(".")[:2]) < (1, 25)


@pytest.mark.skipif(
    OLD_AEC_CHECK,
    reason="PettingZoo < 1.25 expects Dict observations to hold 'observation' and 'action_mask'",
)
@pytest.mark.parametrize("config", CONFIGS, ids=IDS)
def test_aec_api_checks_observations_lie_in_space(config: dict[str, Any]) -> None:
    with contract_warnings_fail():
        api_test(parallel_to_aec(ShiftGrid(**config)), num_cycles=200)


@pytest.mark.parametrize("config", CONFIGS[:2], ids=IDS[:2])
def test_render_modes(config: dict[str, Any]) -> None:
    def env_fn(render_mode: str | None = None) -> Any:
        # render_test first builds a "human" env only to read metadata["render_modes"];
        # ShiftGrid declares no human mode (it would reject it), so that probe gets None.
        mode = None if render_mode == "human" else render_mode
        return parallel_to_aec(ShiftGrid(**config, render_mode=mode))

    render_test(env_fn)
    assert ShiftGrid.metadata["render_modes"] == ["rgb_array", "ansi"]


def test_spaces_match_configuration() -> None:
    env = ShiftGrid(grid_size=12, n_agents=3, view_size=7, global_coords=True)
    space = env.observation_space("agent_2")
    assert space["view"].shape == (4, 7, 7)
    assert space["position"].high.tolist() == [11, 11]
    assert env.action_space("agent_0").n == 4
    assert env.possible_agents == ["agent_0", "agent_1", "agent_2"]
    assert "position" not in ShiftGrid(grid_size=12).observation_space("agent_0").spaces
    # One space object per agent, so seeding one agent's space leaves the others alone.
    assert env.action_space("agent_0") is not env.action_space("agent_1")


def test_pettingzoo_seed_tests() -> None:
    # PettingZoo's own seed checks compare only the first steps; test_seeding.py goes further.
    def make() -> ShiftGrid:
        return ShiftGrid(grid_size=8, n_agents=3, view_size=5, n_obstacles=5, max_steps=30)

    with contract_warnings_fail():
        parallel_seed_test(make)
        seed_test(lambda: parallel_to_aec(make()))
