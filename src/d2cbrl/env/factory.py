"""The environment a run's config describes: :func:`make_env`, the one place it is built."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from d2cbrl.env.protocol import EpisodicGridEnv
from d2cbrl.env.shift_grid import ShiftGrid

if TYPE_CHECKING:  # the config tree imports this package lazily; no import cycle at run time
    from d2cbrl.config import EnvConfig

__all__ = ["make_env"]


def make_env(config: EnvConfig, render_mode: str | None = None) -> EpisodicGridEnv:
    """The environment of ``config`` (a run's ``config.env``), in ``render_mode``."""
    return ShiftGrid(**dataclasses.asdict(config), render_mode=render_mode)
