"""How often a case stored at one cell can be retrieved at another, by grid size.

Run ``python docs/view_aliasing.py`` (a few seconds). Without coordinates a case's problem is the
agent's 9×9 view and retrieval accepts the nearest case closer than ε_d (1.5: up to two cells
differ). For the paper's 20 obstacles on G × G grids it draws layouts as a run does (uniform
obstacles and target, a path from every start) and, for every free cell b of a layout, asks
whether some free cell a — of the same layout (a ≠ b), or of the layout before a shift — shows
a view within ε_d of b's:

- *aliased*: such an a exists, so a case stored at a can be retrieved at b;
- *collision-prone*: for such an a, some move that meets no obstacle at a runs into one at b,
  so a case of a's path can steer the agent at b into that obstacle (a move off the grid is
  no collision).

The views are the layout's static channels (obstacles, target, outside the grid); other agents,
which the view also shows, are left out. Prints a Markdown table (shares of free cells, over
``LAYOUTS`` layouts per grid); the README's Experiment 3 section quotes it.
"""

from __future__ import annotations

import itertools

import numpy as np

from d2cbrl.env.core import MOVES, ViewChannel, padded_channels, view_at
from d2cbrl.env.layouts import Layout, sample_layout, sample_starts

GRID_SIZES = (10, 15, 20, 25, 30)
N_OBSTACLES = 20
N_AGENTS = 2
VIEW_SIZE = 9
EPSILON_D = 1.5
LAYOUTS = 40
SEED = 0


def free_cells(layout: Layout) -> np.ndarray:
    """``(n, 2)`` cells an agent can stand on: neither obstacle nor target."""
    free = ~layout.obstacles
    free[layout.target] = False
    return np.argwhere(free)


def views(layout: Layout, cells: np.ndarray, view_size: int = VIEW_SIZE) -> np.ndarray:
    """``(n, 4, F, F)`` static views (no other agents) of ``cells``."""
    padded = padded_channels(layout.obstacles, layout.target, view_size)
    return np.stack([view_at(padded, int(r), int(c), view_size) for r, c in cells])


def obstacle_moves(view_stack: np.ndarray) -> np.ndarray:
    """``(n, 4)`` bool: each move of :data:`~d2cbrl.env.core.MOVES` (in Action order) runs into
    an obstacle (the agent sits at the centre of its view; a move off the grid is no
    collision: the agent just stays put)."""
    rows, cols = (view_stack.shape[-1] // 2 + MOVES).T
    return view_stack[:, ViewChannel.OBSTACLE, rows, cols] > 0


def cell_aliasing(
    source: Layout, query: Layout, epsilon_d: float = EPSILON_D, view_size: int = VIEW_SIZE
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``query``'s free cells ``(n, 2)`` and, per cell, whether it is aliased and whether it is
    collision-prone (module docstring) with respect to ``source``'s free cells; a cell is never
    its own alias when the layouts are the same object."""
    a_cells, b_cells = free_cells(source), free_cells(query)
    a_views, b_views = views(source, a_cells, view_size), views(query, b_cells, view_size)
    a_flat = a_views.reshape(len(a_cells), -1).astype(np.float64)
    b_flat = b_views.reshape(len(b_cells), -1).astype(np.float64)
    sq = (b_flat**2).sum(1)[:, None] + (a_flat**2).sum(1)[None, :] - 2.0 * b_flat @ a_flat.T
    close = sq < epsilon_d * epsilon_d  # retrieval's own test (exact: the terms are integers)
    if source is query:
        np.fill_diagonal(close, False)
    # a move without obstacle at a (a case there may hold it) but into one at b
    a_hits, b_hits = obstacle_moves(a_views), obstacle_moves(b_views)
    steers_into = (b_hits[:, None, :] & ~a_hits[None, :, :]).any(axis=2)
    return b_cells, close.any(axis=1), (close & steers_into).any(axis=1)


def aliasing(source: Layout, query: Layout) -> tuple[float, float]:
    """Shares of ``query``'s free cells that are aliased and collision-prone."""
    _, aliased, prone = cell_aliasing(source, query)
    return float(aliased.mean()), float(prone.mean())


def measure(grid_size: int, rng: np.random.Generator, layouts: int = LAYOUTS) -> dict[str, float]:
    """Mean shares over ``layouts`` consecutive layouts: within a layout and across a shift."""
    starts = sample_starts(rng, grid_size, N_AGENTS)
    drawn = [sample_layout(rng, grid_size, N_OBSTACLES, starts) for _ in range(layouts + 1)]
    within = np.array([aliasing(layout, layout) for layout in drawn[1:]])
    across = np.array([aliasing(before, after) for before, after in itertools.pairwise(drawn)])
    return {
        "aliased, same layout": within[:, 0].mean(),
        "collision-prone, same layout": within[:, 1].mean(),
        "aliased, after a shift": across[:, 0].mean(),
        "collision-prone, after a shift": across[:, 1].mean(),
    }


def main() -> None:
    rng = np.random.default_rng(SEED)
    rows = {g: measure(g, rng) for g in GRID_SIZES}
    columns = list(next(iter(rows.values())))
    print(f"| G | obstacle density | {' | '.join(columns)} |")
    print("|---:|---:|" + "---:|" * len(columns))
    for g, row in rows.items():
        shares = " | ".join(f"{100 * row[c]:.1f} %" for c in columns)
        print(f"| {g} | {100 * N_OBSTACLES / g**2:.1f} % | {shares} |")
    print(
        f"\nShares of free cells, mean over {LAYOUTS} layouts per grid (seed {SEED}); "
        f"{N_OBSTACLES} obstacles, {VIEW_SIZE}×{VIEW_SIZE} view, ε_d = {EPSILON_D}."
    )


if __name__ == "__main__":
    main()
