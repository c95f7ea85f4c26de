"""The environment a run's config describes: :func:`make_env`, the one place it is built."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from d2cbrl.env.protocol import EpisodicGridEnv
from d2cbrl.env.shift_grid import ShiftGrid

if TYPE_CHECKING:  # the config tree imports this package lazily; no import cycle at run time
    from d2cbrl.config import EnvConfig

__all__ = ["PogemaMissingError", "make_env", "require_packages", "shift_grid_arguments"]


class PogemaMissingError(ValueError):
    """``env.kind=pogema`` where the pogema package (the ``pogema`` extra) is not installed."""


# EnvConfig fields that are not ShiftGrid arguments.
_NOT_SHIFT_GRID = ("kind", "pogema")


def make_env(config: EnvConfig, render_mode: str | None = None) -> EpisodicGridEnv:
    """The environment of ``config`` (a run's ``config.env``), in ``render_mode``: a
    :class:`~d2cbrl.env.ShiftGrid`, or for ``kind="pogema"`` a
    :class:`~d2cbrl.env.pogema.PogemaEnv` (needs the ``pogema`` extra; without it, a
    ValueError that says how to install it)."""
    if config.kind == "pogema":
        from d2cbrl.env.pogema import PogemaEnv  # imports the pogema package, only here

        return PogemaEnv.from_config(config, render_mode=render_mode)
    return ShiftGrid(**shift_grid_arguments(config), render_mode=render_mode)


def require_packages(config: EnvConfig) -> None:
    """The packages the environment of ``config`` needs, imported (:class:`PogemaMissingError`,
    saying how to install it, for POGEMA without its package); nothing for ShiftGrid."""
    if config.kind == "pogema":
        from d2cbrl.env.pogema import require_pogema

        require_pogema()


def shift_grid_arguments(config: EnvConfig) -> dict[str, Any]:
    """The :class:`~d2cbrl.env.ShiftGrid` keyword arguments of a ``kind="shift_grid"``
    config (every field but ``kind`` and the ``pogema`` section)."""
    return {
        f.name: getattr(config, f.name)
        for f in dataclasses.fields(config)
        if f.name not in _NOT_SHIFT_GRID
    }
