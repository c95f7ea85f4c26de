"""World rules of the ShiftGrid gridworld (paper Section VI-A), free of any RL API.

Everything here is a pure function of numpy arrays: how agents move, what a step is worth,
how far the target is (BFS), and what an agent sees. :mod:`d2cbrl.env.shift_grid` wraps these
rules in the PettingZoo API; :mod:`d2cbrl.env.layouts` draws the layouts they act on.

Coordinates are ``(row, col)`` with ``(0, 0)`` the top-left cell; the grid is ``G × G``.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

__all__ = [
    "COLLISION_REWARD",
    "MOVES",
    "STEP_REWARD",
    "TARGET_REWARD",
    "Action",
    "ViewChannel",
    "bfs_distances",
    "move",
    "padded_channels",
    "reached_target",
    "step_reward",
    "view_at",
]


class Action(IntEnum):
    """The four moves of Discrete(4); rows grow downwards, columns to the right."""

    UP = 0  # row - 1
    DOWN = 1  # row + 1
    LEFT = 2  # col - 1
    RIGHT = 3  # col + 1


# (4, 2): (d_row, d_col) of each Action, indexed by the action's value.
MOVES = np.array([[-1, 0], [1, 0], [0, -1], [0, 1]], dtype=np.int64)
MOVES.flags.writeable = False


class ViewChannel(IntEnum):
    """Channels of the egocentric view, in the order they are stacked."""

    OBSTACLE = 0
    TARGET = 1
    AGENTS = 2  # other agents still on the grid
    OUTSIDE = 3  # the cell lies outside the grid


# Section VI-A: "+50 for reaching the target, -50 for colliding with an obstacle, and -1 per step".
STEP_REWARD = -1.0
TARGET_REWARD = 50.0
COLLISION_REWARD = -50.0


def move(
    positions: np.ndarray, actions: np.ndarray, obstacles: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Move all agents at once; return ``(new_positions, collided)``.

    A move off the grid leaves the agent where it is (no penalty); a move into an obstacle
    leaves it where it is and counts as a collision. Agents never block each other.

    Args:
        positions: ``(N, 2)`` int64 cells before the move.
        actions: ``(N,)`` int action values (see :class:`Action`).
        obstacles: ``(G, G)`` bool obstacle map.
    """
    grid_size = obstacles.shape[0]
    wanted = positions + MOVES[actions]  # (N, 2)
    inside = ((wanted >= 0) & (wanted < grid_size)).all(axis=1)  # (N,)
    # Clipping only makes the lookup safe; off-grid moves are rejected by `inside` anyway.
    probe = np.clip(wanted, 0, grid_size - 1)
    collided = inside & obstacles[probe[:, 0], probe[:, 1]]  # (N,)
    stay = ~inside | collided
    new_positions = np.where(stay[:, None], positions, wanted)  # (N, 2)
    return new_positions, collided


def reached_target(positions: np.ndarray, target: tuple[int, int]) -> np.ndarray:
    """``(N,)`` bool: which of the ``(N, 2)`` positions stand on the target."""
    return (positions[:, 0] == target[0]) & (positions[:, 1] == target[1])


def step_reward(collided: np.ndarray, reached: np.ndarray) -> np.ndarray:
    """Per-agent reward of one step (Section VI-A): −1, +50 on the target, −50 on a collision."""
    return STEP_REWARD + TARGET_REWARD * reached + COLLISION_REWARD * collided  # (N,) float64


def bfs_distances(obstacles: np.ndarray, source: tuple[int, int]) -> np.ndarray:
    """``(G, G)`` int64 4-connected shortest-path lengths from ``source``; −1 where unreachable.

    Breadth-first search run as a frontier that grows one ring per iteration, so each
    iteration is a handful of whole-array numpy operations.
    """
    free = ~obstacles
    distances = np.full(obstacles.shape, -1, dtype=np.int64)
    frontier = np.zeros(obstacles.shape, dtype=bool)
    frontier[source] = True
    distances[source] = 0
    depth = 0
    while frontier.any():
        depth += 1
        grown = np.zeros_like(frontier)
        grown[1:, :] |= frontier[:-1, :]
        grown[:-1, :] |= frontier[1:, :]
        grown[:, 1:] |= frontier[:, :-1]
        grown[:, :-1] |= frontier[:, 1:]
        frontier = grown & free & (distances < 0)
        distances[frontier] = depth
    return distances


def padded_channels(obstacles: np.ndarray, target: tuple[int, int], view_size: int) -> np.ndarray:
    """The layout's static view channels, padded so that every view is a plain slice.

    Returns a ``(4, G + 2p, G + 2p)`` uint8 stack with ``p = view_size // 2``: grid cell
    ``(r, c)`` sits at ``(r + p, c + p)``; the border of width ``p`` has only the OUTSIDE
    channel set. The AGENTS channel is left empty: it changes every step.
    """
    pad = view_size // 2
    grid_size = obstacles.shape[0]
    inner = slice(pad, pad + grid_size)
    stack = np.zeros((4, grid_size + 2 * pad, grid_size + 2 * pad), dtype=np.uint8)
    stack[ViewChannel.OBSTACLE, inner, inner] = obstacles
    stack[ViewChannel.TARGET, target[0] + pad, target[1] + pad] = 1
    stack[ViewChannel.OUTSIDE] = 1
    stack[ViewChannel.OUTSIDE, inner, inner] = 0
    return stack


def view_at(padded: np.ndarray, row: int, col: int, view_size: int) -> np.ndarray:
    """``(4, F, F)`` copy of the view centred on cell ``(row, col)``.

    ``view[c, i, j]`` shows cell ``(row − F//2 + i, col − F//2 + j)``; in the padded stack
    of :func:`padded_channels` that window starts exactly at ``(row, col)``.
    """
    return padded[:, row : row + view_size, col : col + view_size].copy()
