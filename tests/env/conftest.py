"""Shared helpers for the ShiftGrid tests: environments on hand-drawn layouts."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from d2cbrl.env import Layout, ShiftGrid

MakeEnv = Callable[..., tuple[ShiftGrid, dict[str, Any], dict[str, Any]]]


@pytest.fixture
def make_env() -> MakeEnv:
    """``make_env(picture, **kwargs)`` → ``(env, observations, infos)`` after a reset.

    The picture uses :meth:`Layout.from_ascii` symbols; grid size and agent count follow it.
    The episode is played on that layout through the documented ``options["layout"]`` hook.
    """

    def build(picture: str, **kwargs: Any) -> tuple[ShiftGrid, dict[str, Any], dict[str, Any]]:
        layout = Layout.from_ascii(picture)
        kwargs.setdefault("view_size", 3)
        kwargs.setdefault("n_obstacles", 0)
        env = ShiftGrid(grid_size=layout.grid_size, n_agents=layout.n_agents, **kwargs)
        observations, infos = env.reset(seed=0, options={"layout": layout})
        return env, observations, infos

    return build
