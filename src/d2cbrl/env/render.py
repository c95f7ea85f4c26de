"""Pictures of the grid worlds: RGB frames (pure numpy), text frames, and GIFs of episodes.

Colours: light background with grey grid lines, dark obstacles, a target as a diamond on a
pale-yellow cell (gold for a target the team shares; in the agent's colour for a target of one
agent, as on POGEMA's per-agent task), each agent a disc of its own colour (agents sharing a
cell are drawn side by side), and optionally a faint tint of each agent's colour over its field
of view. Agents that reached their target have left the grid and are not drawn. ShiftGrid and
POGEMA's adapter draw their ``rgb_array`` frames with :func:`render_map_rgb`.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from d2cbrl.env.layouts import FREE_SYMBOL, OBSTACLE_SYMBOL, TARGET_SYMBOL, Layout

__all__ = [
    "agent_colour",
    "random_policy",
    "render_ansi",
    "render_map_rgb",
    "render_rgb",
    "rollout_frames",
    "write_gif",
]

Policy = Callable[[dict[str, dict[str, Any]]], Mapping[str, int]]

BACKGROUND = (247, 247, 244)
GRID_LINE = (205, 205, 200)
OBSTACLE = (55, 60, 72)
TARGET_CELL = (255, 238, 170)
TARGET_MARK = (225, 150, 0)
# Distinct, saturated colours that keep clear of the obstacle grey and the target gold.
AGENT_PALETTE = (
    (31, 119, 180),  # blue
    (214, 39, 40),  # red
    (44, 160, 44),  # green
    (148, 103, 189),  # purple
    (140, 86, 75),  # brown
    (227, 119, 194),  # pink
    (23, 190, 207),  # cyan
    (20, 40, 110),  # navy
)
VIEW_TINT_ALPHA = 0.10
MULTI_AGENT_SYMBOL = "*"  # ansi: several agents share the cell
MANY_AGENT_SYMBOL = "@"  # ansi: one agent with an index beyond 9


def agent_colour(index: int) -> tuple[int, int, int]:
    """RGB colour of agent ``index``: a fixed palette, then golden-ratio hues beyond it."""
    if index < len(AGENT_PALETTE):
        return AGENT_PALETTE[index]
    hue = (index * 0.618033988749895) % 1.0
    # HSV → RGB with s = 0.65, v = 0.8.
    sector, frac = divmod(hue * 6.0, 1.0)
    v, s = 0.8, 0.65
    p, q, t = v * (1 - s), v * (1 - s * frac), v * (1 - s * (1 - frac))
    rgb = [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][int(sector) % 6]
    r, g, b = (round(255 * x) for x in rgb)
    return (r, g, b)


def default_cell_px(grid_size: int) -> int:
    """Pixels per cell: frames of about 480 px, cells between 4 and 32 px."""
    return max(4, min(32, 480 // grid_size))


@lru_cache(maxsize=64)
def _disc(size: int) -> np.ndarray:
    """``(size, size)`` bool mask of a centred disc."""
    yy, xx = np.mgrid[:size, :size]
    centre = (size - 1) / 2
    mask = (yy - centre) ** 2 + (xx - centre) ** 2 <= (0.4 * size) ** 2
    mask.flags.writeable = False
    return mask


@lru_cache(maxsize=64)
def _diamond(size: int) -> np.ndarray:
    """``(size, size)`` bool mask of a centred diamond."""
    yy, xx = np.mgrid[:size, :size]
    centre = (size - 1) / 2
    mask = np.abs(yy - centre) + np.abs(xx - centre) <= 0.4 * size
    mask.flags.writeable = False
    return mask


def _cells_by_agent(positions: np.ndarray, active: np.ndarray) -> dict[tuple[int, int], list[int]]:
    """Active agents grouped by the cell they stand on, in agent order."""
    cells: dict[tuple[int, int], list[int]] = {}
    for index in np.flatnonzero(active):
        cell = (int(positions[index, 0]), int(positions[index, 1]))
        cells.setdefault(cell, []).append(int(index))
    return cells


def render_rgb(
    layout: Layout,
    positions: np.ndarray,
    active: np.ndarray,
    *,
    view_size: int | None = None,
    cell_px: int | None = None,
) -> np.ndarray:
    """``(H, W, 3)`` uint8 picture of a ShiftGrid world, ``H = W = G·cell_px + 1``.

    Args:
        layout: obstacles and target to draw.
        positions: ``(N, 2)`` agent cells.
        active: ``(N,)`` bool, agents still on the grid.
        view_size: if given, tint each active agent's ``view_size²`` field of view.
        cell_px: pixels per cell (≥ 3); default :func:`default_cell_px`.
    """
    return render_map_rgb(
        layout.obstacles,
        [layout.target],
        positions,
        active,
        view_size=view_size,
        cell_px=cell_px,
    )


def render_map_rgb(
    obstacles: np.ndarray,
    targets: Sequence[tuple[int, int]] | np.ndarray,
    positions: np.ndarray,
    active: np.ndarray,
    *,
    target_colours: Sequence[tuple[int, int, int]] | None = None,
    view_size: int | None = None,
    cell_px: int | None = None,
) -> np.ndarray:
    """``(H·cell_px + 1, W·cell_px + 1, 3)`` uint8 picture of any grid map (the module's
    colours), for ShiftGrid's one shared target and for one target per agent alike.

    Args:
        obstacles: ``(H, W)`` bool, True where an obstacle stands (need not be square).
        targets: ``(T, 2)`` target cells, each drawn as a diamond on a pale-yellow cell;
            targets sharing a cell are drawn side by side.
        positions: ``(N, 2)`` agent cells.
        active: ``(N,)`` bool, agents still on the grid.
        target_colours: the diamond colour of each target (per-agent targets: the agent's
            :func:`agent_colour`); default the shared target's gold.
        view_size: if given, tint each active agent's ``view_size²`` field of view.
        cell_px: pixels per cell (≥ 3); default :func:`default_cell_px` of the longer side.
    """
    height, width = obstacles.shape
    px = default_cell_px(max(height, width)) if cell_px is None else cell_px
    if px < 3:
        raise ValueError(f"cell_px must be >= 3, got {px}")
    target_cells = [(int(row), int(col)) for row, col in np.asarray(targets).reshape(-1, 2)]
    if target_colours is None:
        target_colours = [TARGET_MARK] * len(target_cells)
    if len(target_colours) != len(target_cells):
        raise ValueError(
            f"target_colours has {len(target_colours)} colours for {len(target_cells)} targets"
        )

    cells = np.empty((height, width, 3), dtype=np.float64)  # (H, W, RGB)
    cells[:] = BACKGROUND
    if view_size is not None:
        half = view_size // 2
        for agent in np.flatnonzero(active).tolist():
            row, col = int(positions[agent, 0]), int(positions[agent, 1])
            window = (
                slice(max(0, row - half), row + half + 1),
                slice(max(0, col - half), col + half + 1),
            )
            tint = np.array(agent_colour(agent), dtype=np.float64)
            cells[window] = (1 - VIEW_TINT_ALPHA) * cells[window] + VIEW_TINT_ALPHA * tint
    cells[obstacles] = OBSTACLE
    for cell in target_cells:
        cells[cell] = TARGET_CELL

    canvas = np.empty((height * px + 1, width * px + 1, 3), dtype=np.uint8)
    canvas[:-1, :-1] = np.repeat(np.repeat(np.rint(cells).astype(np.uint8), px, 0), px, 1)
    canvas[::px, :] = GRID_LINE  # grid lines sit on every px-th row / column
    canvas[:, ::px] = GRID_LINE

    by_cell: dict[tuple[int, int], list[tuple[int, int, int]]] = {}
    for cell, mark in zip(target_cells, target_colours, strict=True):
        by_cell.setdefault(cell, []).append(mark)
    for cell, marks in by_cell.items():
        for (top, left, sub), mark in zip(_slots(cell, len(marks), px), marks, strict=True):
            canvas[top : top + sub, left : left + sub][_diamond(sub)] = mark
    for cell, agents in _cells_by_agent(positions, active).items():
        for (top, left, sub), index in zip(_slots(cell, len(agents), px), agents, strict=True):
            canvas[top : top + sub, left : left + sub][_disc(sub)] = agent_colour(index)
    return canvas


def _slots(cell: tuple[int, int], count: int, px: int) -> list[tuple[int, int, int]]:
    """``(top, left, side)`` pixel boxes of ``count`` marks sharing ``cell``: the whole cell
    interior for one, a small grid of equal boxes for several."""
    per_side = math.ceil(math.sqrt(count))
    sub = max(1, (px - 1) // per_side)
    row, col = cell
    slots = []
    for slot in range(count):
        sub_row, sub_col = divmod(slot, per_side)
        slots.append((row * px + 1 + sub_row * sub, col * px + 1 + sub_col * sub, sub))
    return slots


def render_ansi(
    layout: Layout, positions: np.ndarray, active: np.ndarray, *, header: str = ""
) -> str:
    """Text picture: ``.`` free, ``#`` obstacle, ``T`` target, digits for agents.

    ``*`` marks a cell shared by several agents and ``@`` a single agent numbered beyond 9.
    Without agents the grid part reads back with :meth:`Layout.from_ascii`.
    """
    chars = np.full((layout.grid_size, layout.grid_size), FREE_SYMBOL, dtype="<U1")
    chars[layout.obstacles] = OBSTACLE_SYMBOL
    chars[layout.target] = TARGET_SYMBOL
    for cell, agents in _cells_by_agent(positions, active).items():
        if len(agents) > 1:
            chars[cell] = MULTI_AGENT_SYMBOL
        else:
            chars[cell] = str(agents[0]) if agents[0] < 10 else MANY_AGENT_SYMBOL
    lines = [" ".join(row) for row in chars]
    return "\n".join([header, *lines] if header else lines)


def write_gif(frames: Sequence[np.ndarray], path: str | os.PathLike[str], fps: int = 8) -> None:
    """Write ``(H, W, 3)`` uint8 frames as a looping GIF, atomically (temp file + rename).

    Pillow merges identical consecutive frames into one longer frame, so the file may hold
    fewer frames than given; the total duration stays ``len(frames) / fps`` (GIF timing is in
    10 ms units, so ``1000 / fps`` is rounded).
    """
    from PIL import Image  # Pillow is only needed to write files; keep `import d2cbrl.env` light

    if isinstance(fps, bool) or not isinstance(fps, int) or fps < 1:
        raise ValueError(f"fps must be an int >= 1, got {fps!r}")
    if len(frames) == 0:
        raise ValueError("write_gif needs at least one frame")
    shape = np.shape(frames[0])
    for number, frame in enumerate(frames):
        if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8:
            raise ValueError(f"frame {number} must be a uint8 numpy array")
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.shape != shape:
            raise ValueError(f"frame {number} has shape {frame.shape}, expected {shape} (H, W, 3)")

    target = Path(path)
    images = [Image.fromarray(np.ascontiguousarray(frame)) for frame in frames]
    handle, temp_name = tempfile.mkstemp(
        dir=target.parent, prefix=f".{target.name}.", suffix=".tmp"
    )
    os.close(handle)
    try:
        images[0].save(
            temp_name,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=round(1000 / fps),
            loop=0,
        )
        os.replace(temp_name, target)
    except BaseException:
        Path(temp_name).unlink(missing_ok=True)
        raise


def rollout_frames(
    env: ParallelEnv, policy: Policy, *, seed: int, episode: int = 0
) -> list[np.ndarray]:
    """Run episode ``episode`` of the run ``seed`` with ``policy``; return its RGB frames.

    ``policy(observations) -> actions`` gets the observations of the active agents. The list
    holds the frame after reset and one after every step (``steps + 1`` frames).
    """
    if env.render_mode != "rgb_array":
        raise ValueError(f"rollout_frames needs render_mode='rgb_array', got {env.render_mode!r}")
    observations, _ = env.reset(seed=seed, options={"episode": episode})
    frames = [_rgb_frame(env)]
    while env.agents:
        actions = policy({agent: observations[agent] for agent in env.agents})
        observations, *_ = env.step(dict(actions))
        frames.append(_rgb_frame(env))
    return frames


def _rgb_frame(env: ParallelEnv) -> np.ndarray:
    frame = env.render()
    assert isinstance(frame, np.ndarray)  # guaranteed by render_mode == "rgb_array"
    return frame


def random_policy(env: ParallelEnv, rng: np.random.Generator) -> Policy:
    """A policy for :func:`rollout_frames` that picks uniform random actions from ``rng``
    (each agent's ``Discrete(A)`` action space sets ``A``)."""

    n_actions = {}
    for agent in env.possible_agents:
        space = env.action_space(agent)
        if not isinstance(space, spaces.Discrete):
            raise ValueError(f"random_policy needs Discrete action spaces, {agent!r} has {space}")
        n_actions[agent] = int(space.n)

    def policy(observations: dict[str, dict[str, Any]]) -> dict[str, int]:
        return {agent: int(rng.integers(n_actions[agent])) for agent in observations}

    return policy
