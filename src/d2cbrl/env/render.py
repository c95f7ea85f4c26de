"""Pictures of ShiftGrid: RGB frames (pure numpy), text frames, and GIFs of whole episodes.

Colours: light background with grey grid lines, dark obstacles, the target as a gold diamond
on a pale-yellow cell, each agent a disc of its own colour (agents sharing a cell are drawn
side by side), and optionally a faint tint of each agent's colour over its field of view.
Agents that reached the target have left the grid and are not drawn.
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
from pettingzoo import ParallelEnv

from d2cbrl.env.core import Action
from d2cbrl.env.layouts import FREE_SYMBOL, OBSTACLE_SYMBOL, TARGET_SYMBOL, Layout

__all__ = [
    "agent_colour",
    "random_policy",
    "render_ansi",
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
    """``(H, W, 3)`` uint8 picture of the world, ``H = W = G·cell_px + 1``.

    Args:
        layout: obstacles and target to draw.
        positions: ``(N, 2)`` agent cells.
        active: ``(N,)`` bool, agents still on the grid.
        view_size: if given, tint each active agent's ``view_size²`` field of view.
        cell_px: pixels per cell (≥ 3); default :func:`default_cell_px`.
    """
    grid_size = layout.grid_size
    px = default_cell_px(grid_size) if cell_px is None else cell_px
    if px < 3:
        raise ValueError(f"cell_px must be >= 3, got {px}")

    cells = np.empty((grid_size, grid_size, 3), dtype=np.float64)  # (G, G, RGB)
    cells[:] = BACKGROUND
    if view_size is not None:
        half = view_size // 2
        for agent in np.flatnonzero(active).tolist():
            row, col = int(positions[agent, 0]), int(positions[agent, 1])
            window = (
                slice(max(0, row - half), row + half + 1),
                slice(max(0, col - half), col + half + 1),
            )
            colour = np.array(agent_colour(agent), dtype=np.float64)
            cells[window] = (1 - VIEW_TINT_ALPHA) * cells[window] + VIEW_TINT_ALPHA * colour
    cells[layout.obstacles] = OBSTACLE
    cells[layout.target] = TARGET_CELL

    side = grid_size * px + 1
    canvas = np.empty((side, side, 3), dtype=np.uint8)
    canvas[:-1, :-1] = np.repeat(np.repeat(np.rint(cells).astype(np.uint8), px, 0), px, 1)
    canvas[::px, :] = GRID_LINE  # grid lines sit on every px-th row / column
    canvas[:, ::px] = GRID_LINE

    inner = px - 1  # interior pixels of a cell
    target_row, target_col = layout.target
    top, left = target_row * px + 1, target_col * px + 1
    box = canvas[top : top + inner, left : left + inner]
    box[_diamond(inner)] = TARGET_MARK

    for (row, col), agents in _cells_by_agent(positions, active).items():
        per_side = math.ceil(math.sqrt(len(agents)))  # several agents: a small grid of discs
        sub = max(1, inner // per_side)
        for slot, index in enumerate(agents):
            sub_row, sub_col = divmod(slot, per_side)
            top = row * px + 1 + sub_row * sub
            left = col * px + 1 + sub_col * sub
            canvas[top : top + sub, left : left + sub][_disc(sub)] = agent_colour(index)
    return canvas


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
    """A policy for :func:`rollout_frames` that picks uniform random actions from ``rng``."""

    def policy(observations: dict[str, dict[str, Any]]) -> dict[str, int]:
        return {agent: int(rng.integers(len(Action))) for agent in observations}

    return policy
