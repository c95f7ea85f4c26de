"""The environments: the protocol the learners need, and ShiftGrid, the paper's multi-agent
gridworld with episodic distributional shift.

- :mod:`~d2cbrl.env.protocol`: :class:`EpisodicGridEnv`, what Algorithm 1 needs from an
  environment (the one place it is written down), :func:`env_spec`, :func:`protocol_test`.
- :mod:`~d2cbrl.env.core`: world rules (moves, rewards, BFS, views), plain numpy.
- :mod:`~d2cbrl.env.layouts`: :class:`Layout`, the seeded layout streams and shift schedules.
- :mod:`~d2cbrl.env.shift_grid`: :class:`ShiftGrid`, the PettingZoo ``ParallelEnv`` (env card).
- :mod:`~d2cbrl.env.render`: RGB / text frames, GIFs of episodes.
- :mod:`~d2cbrl.env.factory`: :func:`make_env`, the environment of a run's ``config.env``, and
  :func:`require_packages`, the packages it needs.
"""

from d2cbrl.env.core import Action, ViewChannel
from d2cbrl.env.factory import PogemaMissingError, make_env, require_packages, shift_grid_arguments
from d2cbrl.env.layouts import (
    DriftObstacles,
    FullResample,
    Layout,
    LayoutSpec,
    ObstaclesOnly,
    ShiftSchedule,
    TargetOnly,
)
from d2cbrl.env.protocol import EnvSpec, EpisodicGridEnv, env_spec, protocol_test
from d2cbrl.env.render import random_policy, rollout_frames, write_gif
from d2cbrl.env.shift_grid import ShiftGrid

__all__ = [
    "Action",
    "DriftObstacles",
    "EnvSpec",
    "EpisodicGridEnv",
    "FullResample",
    "Layout",
    "LayoutSpec",
    "ObstaclesOnly",
    "PogemaMissingError",
    "ShiftGrid",
    "ShiftSchedule",
    "TargetOnly",
    "ViewChannel",
    "env_spec",
    "make_env",
    "protocol_test",
    "random_policy",
    "require_packages",
    "rollout_frames",
    "shift_grid_arguments",
    "write_gif",
]
