"""Shared helpers for the RL tests: random transitions and DQNs filled with them."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
import torch

from d2cbrl.config import DQNConfig
from d2cbrl.env import EnvSpec
from d2cbrl.rl import BatchedDQN, Transition

MakeStep = Callable[..., Transition]
MakeDQN = Callable[..., BatchedDQN]


def random_step(
    rng: np.random.Generator,
    n_agents: int,
    view_size: int = 9,
    *,
    grid_size: int = 10,
    global_coords: bool = False,
    channels: int = 4,
    n_actions: int = 4,
) -> Transition:
    """One random environment step for N agents (raw grid positions)."""
    shape = (n_agents, channels, view_size, view_size)

    def positions() -> np.ndarray | None:
        return rng.integers(0, grid_size, (n_agents, 2)) if global_coords else None

    return Transition(
        view=(rng.random(shape) < 0.3).astype(np.uint8),
        position=positions(),
        action=rng.integers(0, n_actions, n_agents),
        reward=rng.normal(size=n_agents).astype(np.float32),
        next_view=(rng.random(shape) < 0.3).astype(np.uint8),
        next_position=positions(),
        terminated=rng.random(n_agents) < 0.3,
        from_case=rng.random(n_agents) < 0.5,
    )


@pytest.fixture
def make_step() -> MakeStep:
    """``make_step(rng, n_agents, view_size=9, *, grid_size, global_coords)``."""
    return random_step


@pytest.fixture
def make_dqn() -> MakeDQN:
    """``make_dqn(n_agents, *, global_coords=False, fill=0, seed=0, data_seed=99,
    device="cpu", **dqn)``: a small-view DQN whose replays hold ``fill`` random transitions per
    agent."""

    def build(
        n_agents: int,
        *,
        global_coords: bool = False,
        fill: int = 0,
        seed: int = 0,
        rng_seed: int | None = None,
        data_seed: int = 99,
        view_size: int = 9,
        grid_size: int = 10,
        channels: int = 4,
        n_actions: int = 4,
        device: str = "cpu",
        **dqn: Any,
    ) -> BatchedDQN:
        dqn.setdefault("replay_capacity", 200)
        dqn.setdefault("learning_starts", 20)
        dqn.setdefault("batch_size", 8)
        high = (grid_size - 1, grid_size - 1) if global_coords else None
        batched = BatchedDQN(
            EnvSpec(n_agents, (channels, view_size, view_size), n_actions, high),
            config=DQNConfig(**dqn),
            torch_generator=torch.Generator().manual_seed(seed),
            rng=np.random.default_rng(seed if rng_seed is None else rng_seed),
            device=device,
        )
        data = np.random.default_rng(data_seed)
        everyone = np.ones(n_agents, dtype=bool)
        for _ in range(fill):
            step = random_step(
                data,
                n_agents,
                view_size,
                grid_size=grid_size,
                global_coords=global_coords,
                channels=channels,
                n_actions=n_actions,
            )
            batched.store(step, everyone)
        return batched

    return build
