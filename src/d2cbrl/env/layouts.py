"""Layouts of ShiftGrid and the shift schedules that draw them.

A run is fixed by its seed. The agents' start cells are drawn once per run; layout ``k``
(covering episodes ``[k·n, (k+1)·n)``, ``n = shift_every``) is a pure function of
``(seed, k)``, drawn from its own :class:`numpy.random.SeedSequence` child. Two consequences:
every algorithm run with one seed meets the same layouts whatever its agents do (paired
comparisons), and any layout can be rebuilt directly, which is how a run resumes from a
checkpoint.

A :class:`ShiftSchedule` decides *what* changes at a shift; the environment decides *when*
(every ``shift_every`` episodes). The paper's schedule (Section VI-A) is :class:`FullResample`.
:data:`SHIFT_SCHEDULES` names the four built in (the config's ``env.shift_schedule``).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from d2cbrl.checks import is_int
from d2cbrl.env.core import bfs_distances

__all__ = [
    "ENV_STREAM",
    "LAYOUT_STREAM",
    "MAX_LAYOUT_TRIES",
    "SHIFT_SCHEDULES",
    "STARTS_STREAM",
    "DriftObstacles",
    "FullResample",
    "Layout",
    "LayoutSpec",
    "ObstaclesOnly",
    "ShiftSchedule",
    "TargetOnly",
    "all_reachable",
    "make_schedule",
    "sample_layout",
    "sample_starts",
]

# Spawn keys of the environment's random streams. The leading namespace keeps them apart from
# the children a trainer gets from `SeedSequence(seed).spawn(n)` (spawn keys (0,), (1,), …), so
# layouts are never correlated with, say, exploration noise drawn from the same seed.
ENV_STREAM = 0xD2CB
STARTS_STREAM = 0
LAYOUT_STREAM = 1

# Rejection sampling gives up after this many draws; at the paper's density (20 obstacles in
# 900 cells) the first draw almost always succeeds.
MAX_LAYOUT_TRIES = 10_000

# Symbols of Layout.from_ascii and of the "ansi" render.
FREE_SYMBOL = "."
OBSTACLE_SYMBOL = "#"
TARGET_SYMBOL = "T"


def _readonly(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class Layout:
    """One arrangement of the world: obstacles, target and the agents' start cells.

    Arrays are copied on construction and stored read-only, so a layout can be shared freely.
    Construction validates the geometry (shapes, bounds, no overlap of obstacles, target and
    starts); reachability is checked by :meth:`reachable`.

    Attributes:
        obstacles: ``(G, G)`` bool, True where an obstacle stands.
        target: ``(row, col)`` of the target.
        starts: ``(N, 2)`` int64, start cell of agent ``i`` in row ``i``.
    """

    obstacles: np.ndarray
    target: tuple[int, int]
    starts: np.ndarray

    def __post_init__(self) -> None:
        raw = np.asarray(self.obstacles)
        if raw.ndim != 2 or raw.shape[0] != raw.shape[1] or raw.shape[0] < 1:
            raise ValueError(f"Layout.obstacles must be a square (G, G) array, got {raw.shape}")
        if raw.dtype != np.bool_ and not np.isin(raw, (0, 1)).all():
            raise ValueError("Layout.obstacles must hold booleans (or 0/1)")
        obstacles = _readonly(raw.astype(bool, copy=True))
        grid_size = obstacles.shape[0]

        target = tuple(self.target)
        if len(target) != 2 or not all(is_int(v) for v in target):
            raise ValueError(f"Layout.target must be a (row, col) pair of ints, got {self.target}")
        row, col = int(target[0]), int(target[1])
        if not (0 <= row < grid_size and 0 <= col < grid_size):
            raise ValueError(f"Layout.target {(row, col)} lies outside the {grid_size}² grid")
        if obstacles[row, col]:
            raise ValueError(f"Layout.target {(row, col)} is on an obstacle")

        raw_starts = np.asarray(self.starts)
        if raw_starts.ndim != 2 or raw_starts.shape[1] != 2 or raw_starts.shape[0] < 1:
            raise ValueError(f"Layout.starts must have shape (N, 2), got {raw_starts.shape}")
        if not np.issubdtype(raw_starts.dtype, np.integer):
            raise ValueError(f"Layout.starts must hold integers, got dtype {raw_starts.dtype}")
        starts = _readonly(raw_starts.astype(np.int64, copy=True))
        if ((starts < 0) | (starts >= grid_size)).any():
            raise ValueError(f"Layout.starts has cells outside the {grid_size}² grid")
        if obstacles[starts[:, 0], starts[:, 1]].any():
            raise ValueError("Layout.starts has an agent on an obstacle")
        if ((starts[:, 0] == row) & (starts[:, 1] == col)).any():
            raise ValueError(f"Layout.starts has an agent on the target {(row, col)}")

        object.__setattr__(self, "obstacles", obstacles)
        object.__setattr__(self, "target", (row, col))
        object.__setattr__(self, "starts", starts)

    @property
    def grid_size(self) -> int:
        """G, the side of the square grid."""
        return int(self.obstacles.shape[0])

    @property
    def n_agents(self) -> int:
        """N, the number of start cells."""
        return int(self.starts.shape[0])

    def distances(self) -> np.ndarray:
        """``(G, G)`` BFS distances to the target (−1 where the target cannot be reached)."""
        return bfs_distances(self.obstacles, self.target)

    def reachable(self) -> bool:
        """Whether a 4-connected obstacle-free path leads from every start to the target."""
        return all_reachable(self.obstacles, self.target, self.starts)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Layout):
            return NotImplemented
        return (
            self.target == other.target
            and np.array_equal(self.obstacles, other.obstacles)
            and np.array_equal(self.starts, other.starts)
        )

    __hash__ = None  # type: ignore[assignment]  # mutable-looking arrays inside: not hashable

    @classmethod
    def from_ascii(cls, text: str) -> Layout:
        """Build a layout from a picture, one text row per grid row (spaces are ignored).

        ``.`` free, ``#`` obstacle, ``T`` the target, ``0``–``9`` the start of agent 0–9::

            Layout.from_ascii('''
                0 . #
                . # .
                1 . T
            ''')
        """
        rows = [line.replace(" ", "") for line in text.strip().splitlines() if line.strip()]
        grid_size = len(rows)
        if any(len(row) != grid_size for row in rows):
            raise ValueError(f"Layout.from_ascii needs a square picture, got rows {rows}")
        obstacles = np.zeros((grid_size, grid_size), dtype=bool)
        targets: list[tuple[int, int]] = []
        starts: dict[int, tuple[int, int]] = {}
        for r, row in enumerate(rows):
            for c, char in enumerate(row):
                if char == OBSTACLE_SYMBOL:
                    obstacles[r, c] = True
                elif char == TARGET_SYMBOL:
                    targets.append((r, c))
                elif char.isdigit():
                    if int(char) in starts:
                        raise ValueError(f"Layout.from_ascii: agent {char} appears twice")
                    starts[int(char)] = (r, c)
                elif char != FREE_SYMBOL:
                    raise ValueError(f"Layout.from_ascii: unknown symbol {char!r}")
        if len(targets) != 1:
            raise ValueError(f"Layout.from_ascii needs exactly one target, got {len(targets)}")
        if sorted(starts) != list(range(len(starts))) or not starts:
            raise ValueError(f"Layout.from_ascii needs agents 0..N-1, got {sorted(starts)}")
        return cls(obstacles, targets[0], np.array([starts[i] for i in range(len(starts))]))


def all_reachable(obstacles: np.ndarray, target: tuple[int, int], starts: np.ndarray) -> bool:
    """Whether every ``(N, 2)`` start has a 4-connected obstacle-free path to ``target``."""
    distances = bfs_distances(obstacles, target)
    return bool((distances[starts[:, 0], starts[:, 1]] >= 0).all())


def sample_starts(rng: np.random.Generator, grid_size: int, n_agents: int) -> np.ndarray:
    """``(N, 2)`` int64 distinct start cells drawn uniformly over the grid."""
    flat = rng.choice(grid_size * grid_size, size=n_agents, replace=False)
    return np.stack(np.divmod(flat, grid_size), axis=1).astype(np.int64)


def _free_cells(grid_size: int, taken: np.ndarray) -> np.ndarray:
    """Sorted flat indices of the cells not in the ``(K, 2)`` array ``taken``."""
    return np.setdiff1d(np.arange(grid_size * grid_size), taken[:, 0] * grid_size + taken[:, 1])


def _obstacle_map(grid_size: int, flat: np.ndarray) -> np.ndarray:
    obstacles = np.zeros(grid_size * grid_size, dtype=bool)
    obstacles[flat] = True
    return obstacles.reshape(grid_size, grid_size)


def _too_dense(what: str, grid_size: int, n_obstacles: int) -> RuntimeError:
    return RuntimeError(
        f"no layout with every start connected to the target after {MAX_LAYOUT_TRIES} draws "
        f"({what}, grid_size={grid_size}, n_obstacles={n_obstacles}): lower n_obstacles"
    )


def sample_layout(
    rng: np.random.Generator, grid_size: int, n_obstacles: int, starts: np.ndarray
) -> Layout:
    """Draw target and obstacles uniformly over the non-start cells until all starts reach it.

    The paper's resampling (Section VI-A): "resampling both obstacle and target positions
    uniformly at random over valid grid cells, subject to non-overlap constraints". Rejection
    keeps the draw uniform over the layouts that have a path from every start (BFS).
    """
    candidates = _free_cells(grid_size, starts)
    for _ in range(MAX_LAYOUT_TRIES):
        cells = rng.choice(candidates, size=n_obstacles + 1, replace=False)
        target = (int(cells[0] // grid_size), int(cells[0] % grid_size))
        obstacles = _obstacle_map(grid_size, cells[1:])
        if all_reachable(obstacles, target, starts):
            return Layout(obstacles, target, starts)
    raise _too_dense("full resample", grid_size, n_obstacles)


@dataclass(frozen=True)
class LayoutSpec:
    """Everything a schedule may draw layouts from: the run's seed and the world's sizes.

    ``starts`` (the run's fixed start cells) is derived from the seed on construction.
    Hashable, so schedules can key caches on it.
    """

    seed: int
    grid_size: int
    n_agents: int
    n_obstacles: int
    starts: tuple[tuple[int, int], ...] = field(init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        rng = np.random.default_rng(
            np.random.SeedSequence(self.seed, spawn_key=(ENV_STREAM, STARTS_STREAM))
        )
        drawn = sample_starts(rng, self.grid_size, self.n_agents)
        object.__setattr__(self, "starts", tuple((int(r), int(c)) for r, c in drawn))

    def starts_array(self) -> np.ndarray:
        """``(N, 2)`` int64 start cells (a fresh array)."""
        return np.array(self.starts, dtype=np.int64).reshape(self.n_agents, 2)

    def rng(self, index: int) -> np.random.Generator:
        """The generator of layout ``index``: its own SeedSequence child, cheap to rebuild."""
        key = (ENV_STREAM, LAYOUT_STREAM, index)
        return np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=key))


@runtime_checkable
class ShiftSchedule(Protocol):
    """What the world looks like after each shift.

    The environment calls ``layout(index, spec)`` for layout ``index`` (episodes
    ``[index·n, (index+1)·n)``) in any order — resuming a run jumps straight to a late layout —
    so it must be a pure function of ``(index, spec)``. Draw randomness only from
    ``spec.rng(index)``. A schedule that builds layout ``k`` from layout ``k − 1`` recomputes
    the chain deterministically (and may cache it), as :class:`DriftObstacles` does.
    """

    def layout(self, index: int, spec: LayoutSpec) -> Layout:
        """Layout number ``index`` of the run described by ``spec``."""
        ...


class FullResample:
    """The paper's schedule: every shift redraws obstacles and target (:func:`sample_layout`)."""

    def layout(self, index: int, spec: LayoutSpec) -> Layout:
        """Layout ``index``: a fresh uniform draw from ``spec.rng(index)``."""
        return sample_layout(spec.rng(index), spec.grid_size, spec.n_obstacles, spec.starts_array())

    def __repr__(self) -> str:
        return "FullResample()"


class TargetOnly:
    """Obstacles stay those of layout 0; each shift redraws only the target.

    The new target is uniform over the non-start cells connected to the starts (which, by
    layout 0's construction, form one component), so no rejection is needed.
    """

    def layout(self, index: int, spec: LayoutSpec) -> Layout:
        """Layout ``index``: layout 0's obstacles with a target drawn from ``spec.rng(index)``."""
        base = FullResample().layout(0, spec)
        if index == 0:
            return base
        distances = base.distances()
        distances[base.starts[:, 0], base.starts[:, 1]] = -1  # a target never sits on a start
        candidates = np.flatnonzero(distances >= 0)
        flat = int(spec.rng(index).choice(candidates))
        return Layout(base.obstacles, divmod(flat, spec.grid_size), base.starts)

    def __repr__(self) -> str:
        return "TargetOnly()"


class ObstaclesOnly:
    """The target stays that of layout 0; each shift redraws only the obstacles (with BFS)."""

    def layout(self, index: int, spec: LayoutSpec) -> Layout:
        """Layout ``index``: layout 0's target with obstacles drawn from ``spec.rng(index)``."""
        base = FullResample().layout(0, spec)
        if index == 0:
            return base
        rng = spec.rng(index)
        taken = np.vstack([base.starts, np.array([base.target])])
        candidates = _free_cells(spec.grid_size, taken)
        for _ in range(MAX_LAYOUT_TRIES):
            obstacles = _obstacle_map(
                spec.grid_size, rng.choice(candidates, size=spec.n_obstacles, replace=False)
            )
            if all_reachable(obstacles, base.target, base.starts):
                return Layout(obstacles, base.target, base.starts)
        raise _too_dense("obstacles only", spec.grid_size, spec.n_obstacles)

    def __repr__(self) -> str:
        return "ObstaclesOnly()"


class DriftObstacles:
    """Gradual drift: each shift moves ``n_moved`` obstacles of the previous layout elsewhere.

    Layout 0 is the paper's full draw; layout ``k`` moves ``min(n_moved, n_obstacles)`` random
    obstacles of layout ``k − 1`` to random free cells (redrawn until every start still reaches
    the target), using ``spec.rng(k)``. The chain is recomputed from the last cached layout, so
    random access gives the same layouts as walking the run; chains of the ``cached_runs`` most
    recently used runs are kept.
    """

    def __init__(self, n_moved: int = 2, cached_runs: int = 8) -> None:
        if not is_int(n_moved) or n_moved < 1:
            raise ValueError(f"DriftObstacles.n_moved must be an int >= 1, got {n_moved!r}")
        if not is_int(cached_runs) or cached_runs < 1:
            raise ValueError(f"DriftObstacles.cached_runs must be >= 1, got {cached_runs!r}")
        self.n_moved = int(n_moved)
        self.cached_runs = int(cached_runs)
        self._chains: OrderedDict[LayoutSpec, list[Layout]] = OrderedDict()

    def layout(self, index: int, spec: LayoutSpec) -> Layout:
        """Layout ``index`` of the drift chain that starts from the paper's layout 0."""
        chain = self._chains.pop(spec, None) or [FullResample().layout(0, spec)]
        self._chains[spec] = chain  # most recently used last
        while len(self._chains) > self.cached_runs:
            self._chains.popitem(last=False)
        while len(chain) <= index:
            chain.append(self._drift(chain[-1], spec.rng(len(chain))))
        return chain[index]

    def _drift(self, previous: Layout, rng: np.random.Generator) -> Layout:
        grid_size = previous.grid_size
        placed = np.flatnonzero(previous.obstacles)
        taken = np.vstack([previous.starts, np.array([previous.target])])
        empty = np.setdiff1d(_free_cells(grid_size, taken), placed)
        n_moved = min(self.n_moved, placed.size, empty.size)
        for _ in range(MAX_LAYOUT_TRIES):
            removed = rng.choice(placed, size=n_moved, replace=False)
            added = rng.choice(empty, size=n_moved, replace=False)
            obstacles = _obstacle_map(grid_size, np.union1d(np.setdiff1d(placed, removed), added))
            if all_reachable(obstacles, previous.target, previous.starts):
                return Layout(obstacles, previous.target, previous.starts)
        raise _too_dense("drift", grid_size, placed.size)

    def __repr__(self) -> str:
        return f"DriftObstacles(n_moved={self.n_moved})"


#: The built-in schedules by name (``env.shift_schedule``): what a shift changes.
SHIFT_SCHEDULES: dict[str, Callable[[], ShiftSchedule]] = {
    "full_resample": FullResample,
    "target_only": TargetOnly,
    "obstacles_only": ObstaclesOnly,
    "drift_obstacles": DriftObstacles,  # 2 obstacles moved per shift
}


def make_schedule(name: str) -> ShiftSchedule:
    """A fresh schedule of :data:`SHIFT_SCHEDULES`; ValueError naming the valid ones otherwise."""
    if name not in SHIFT_SCHEDULES:
        raise ValueError(
            f"shift_schedule must be a ShiftSchedule or one of {', '.join(SHIFT_SCHEDULES)}, "
            f"got {name!r}"
        )
    return SHIFT_SCHEDULES[name]()
