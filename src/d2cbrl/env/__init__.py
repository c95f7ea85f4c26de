"""ShiftGrid, the paper's multi-agent gridworld with episodic distributional shift.

- :mod:`~d2cbrl.env.core`: world rules (moves, rewards, BFS, views), plain numpy.
- :mod:`~d2cbrl.env.layouts`: :class:`Layout`, the seeded layout streams and shift schedules.
- :mod:`~d2cbrl.env.shift_grid`: :class:`ShiftGrid`, the PettingZoo ``ParallelEnv`` (env card).
- :mod:`~d2cbrl.env.render`: RGB / text frames, GIFs of episodes.
"""

from d2cbrl.env.core import Action, ViewChannel
from d2cbrl.env.layouts import (
    DriftObstacles,
    FullResample,
    Layout,
    LayoutSpec,
    ObstaclesOnly,
    ShiftSchedule,
    TargetOnly,
)
from d2cbrl.env.render import random_policy, rollout_frames, write_gif
from d2cbrl.env.shift_grid import ShiftGrid

__all__ = [
    "Action",
    "DriftObstacles",
    "FullResample",
    "Layout",
    "LayoutSpec",
    "ObstaclesOnly",
    "ShiftGrid",
    "ShiftSchedule",
    "TargetOnly",
    "ViewChannel",
    "random_policy",
    "rollout_frames",
    "write_gif",
]
