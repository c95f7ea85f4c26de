"""Layout invariants (property-based), BFS, the Layout type and the shift schedules."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from itertools import pairwise

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from d2cbrl.env import DriftObstacles, FullResample, Layout, ObstaclesOnly, TargetOnly
from d2cbrl.env.core import bfs_distances
from d2cbrl.env.layouts import LayoutSpec

SCHEDULES = [FullResample, TargetOnly, ObstaclesOnly, DriftObstacles]


def reference_bfs(obstacles: np.ndarray, source: tuple[int, int]) -> np.ndarray:
    """Textbook queue BFS, to check the vectorised one against."""
    grid = obstacles.shape[0]
    distances = np.full(obstacles.shape, -1, dtype=np.int64)
    distances[source] = 0
    queue = deque([source])
    while queue:
        row, col = queue.popleft()
        for d_row, d_col in ((-1, 0), (1, 0), (0, -1), (0, 1)):
            r, c = row + d_row, col + d_col
            if 0 <= r < grid and 0 <= c < grid and not obstacles[r, c] and distances[r, c] < 0:
                distances[r, c] = distances[row, col] + 1
                queue.append((r, c))
    return distances


@st.composite
def specs(draw: st.DrawFn) -> LayoutSpec:
    """Run specs over many seeds and sizes, up to a density where rejection stays quick."""
    grid_size = draw(st.integers(2, 16))
    n_agents = draw(st.integers(1, min(8, grid_size * grid_size - 1)))
    free = grid_size * grid_size - n_agents - 1
    n_obstacles = draw(st.integers(0, int(0.3 * free)))
    return LayoutSpec(draw(st.integers(0, 2**63)), grid_size, n_agents, n_obstacles)


def assert_valid(layout: Layout, spec: LayoutSpec) -> None:
    grid = spec.grid_size
    assert layout.obstacles.shape == (grid, grid) and layout.obstacles.dtype == bool
    assert int(layout.obstacles.sum()) == spec.n_obstacles
    assert layout.starts.tolist() == [list(s) for s in spec.starts]
    start_cells = {tuple(s) for s in layout.starts.tolist()}
    assert len(start_cells) == spec.n_agents  # distinct starts
    assert layout.target not in start_cells
    assert not layout.obstacles[layout.target]
    assert not layout.obstacles[layout.starts[:, 0], layout.starts[:, 1]].any()
    distances = reference_bfs(layout.obstacles, layout.target)
    assert (distances[layout.starts[:, 0], layout.starts[:, 1]] > 0).all()  # a path exists
    assert not layout.obstacles.flags.writeable and not layout.starts.flags.writeable


@settings(max_examples=150, deadline=None)
@given(spec=specs(), index=st.integers(0, 1000))
def test_paper_layouts_satisfy_every_invariant(spec: LayoutSpec, index: int) -> None:
    layout = FullResample().layout(index, spec)
    assert_valid(layout, spec)
    assert FullResample().layout(index, spec) == layout  # a pure function of (seed, index)


@settings(max_examples=40, deadline=None)
@given(spec=specs(), schedule=st.sampled_from(SCHEDULES[1:]))
def test_every_schedule_keeps_the_invariants(spec: LayoutSpec, schedule: type) -> None:
    for index in range(4):
        assert_valid(schedule().layout(index, spec), spec)


@settings(max_examples=100, deadline=None)
@given(
    grid=st.integers(1, 12),
    density=st.floats(0, 0.6),
    seed=st.integers(0, 2**32),
)
def test_bfs_matches_a_textbook_queue_bfs(grid: int, density: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    obstacles = rng.random((grid, grid)) < density
    source = (int(rng.integers(grid)), int(rng.integers(grid)))
    obstacles[source] = False
    np.testing.assert_array_equal(
        bfs_distances(obstacles, source), reference_bfs(obstacles, source)
    )


def test_unreachable_layouts_are_detected() -> None:
    walled = Layout.from_ascii(
        """
        0 # .
        # . .
        . . T
        """
    )
    assert not walled.reachable()
    assert walled.distances()[0, 0] == -1


def test_layout_zero_is_the_same_for_every_schedule() -> None:
    spec = LayoutSpec(3, 10, 2, 10)
    first = FullResample().layout(0, spec)
    assert all(schedule().layout(0, spec) == first for schedule in SCHEDULES)


def test_target_only_keeps_the_obstacles_and_moves_the_target() -> None:
    spec = LayoutSpec(8, 10, 3, 15)
    layouts = [TargetOnly().layout(k, spec) for k in range(6)]
    assert all(np.array_equal(lay.obstacles, layouts[0].obstacles) for lay in layouts)
    assert len({lay.target for lay in layouts}) >= 5


def test_obstacles_only_keeps_the_target_and_moves_the_obstacles() -> None:
    spec = LayoutSpec(8, 10, 3, 15)
    layouts = [ObstaclesOnly().layout(k, spec) for k in range(6)]
    assert all(lay.target == layouts[0].target for lay in layouts)
    assert all(not np.array_equal(a.obstacles, b.obstacles) for a, b in pairwise(layouts))


def test_drift_moves_exactly_n_obstacles_per_shift_and_supports_random_access() -> None:
    spec = LayoutSpec(5, 12, 2, 20)
    walked = DriftObstacles(n_moved=3)
    chain = [walked.layout(k, spec) for k in range(8)]
    for before, after in pairwise(chain):
        assert int(after.obstacles.sum()) == 20
        assert int((before.obstacles & ~after.obstacles).sum()) == 3  # removed
        assert int((after.obstacles & ~before.obstacles).sum()) == 3  # added
        assert after.target == before.target
    fresh = DriftObstacles(n_moved=3)
    assert fresh.layout(7, spec) == chain[7]  # computed cold
    assert fresh.layout(3, spec) == chain[3]  # and backwards from the cache


def test_drift_cache_is_bounded_and_keyed_by_run() -> None:
    schedule = DriftObstacles(n_moved=1, cached_runs=2)
    specs_ = [LayoutSpec(seed, 8, 2, 6) for seed in range(4)]
    expected = [DriftObstacles(n_moved=1).layout(3, spec) for spec in specs_]
    assert [schedule.layout(3, spec) for spec in specs_] == expected
    assert len(schedule._chains) == 2
    assert expected[0] != expected[1]


def test_layout_copies_its_inputs_and_is_read_only() -> None:
    obstacles = np.zeros((3, 3), dtype=bool)
    obstacles[0, 2] = True
    starts = np.array([[0, 0]])
    layout = Layout(obstacles, (2, 2), starts)
    obstacles[1, 1] = True
    starts[0] = (1, 1)
    assert not layout.obstacles[1, 1] and layout.starts.tolist() == [[0, 0]]
    with pytest.raises(ValueError, match="read-only"):
        layout.obstacles[0, 0] = True
    with pytest.raises(ValueError, match="read-only"):
        layout.starts[0, 0] = 2
    assert layout.starts.dtype == np.int64 and layout.target == (2, 2)
    assert isinstance(layout.target[0], int)


def test_from_ascii_reads_the_picture() -> None:
    layout = Layout.from_ascii(
        """
        1 . #
        . # .
        0 . T
        """
    )
    assert layout.grid_size == 3 and layout.n_agents == 2
    assert layout.obstacles.tolist() == [[False, False, True], [False, True, False], [False] * 3]
    assert layout.target == (2, 2)
    assert layout.starts.tolist() == [[2, 0], [0, 0]]


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: Layout(np.zeros((2, 3), bool), (0, 0), [[1, 1]]), "square"),
        (lambda: Layout(np.full((2, 2), 0.5), (0, 0), [[1, 1]]), "booleans"),
        (lambda: Layout(np.zeros((2, 2), bool), (0, 2), [[1, 1]]), "outside"),
        (lambda: Layout(np.zeros((2, 2), bool), (0.0, 1), [[1, 1]]), "ints"),
        (lambda: Layout(np.eye(2, dtype=bool), (0, 0), [[0, 1]]), "target .* obstacle"),
        (lambda: Layout(np.eye(2, dtype=bool), (0, 1), [[1, 1]]), "start.*obstacle"),
        (lambda: Layout(np.zeros((2, 2), bool), (0, 1), [[0, 1]]), "on the target"),
        (lambda: Layout(np.zeros((2, 2), bool), (0, 1), [[0, 2]]), "outside"),
        (lambda: Layout(np.zeros((2, 2), bool), (0, 1), [1, 1]), r"\(N, 2\)"),
        (lambda: Layout(np.zeros((2, 2), bool), (0, 1), [[0.5, 1]]), "integers"),
        (lambda: Layout.from_ascii("0 .\n. ."), "one target"),
        (lambda: Layout.from_ascii("0 T\n. . ."), "square"),
        (lambda: Layout.from_ascii("1 T\n. ."), "agents 0..N-1"),
        (lambda: Layout.from_ascii("0 T\n0 ."), "twice"),
        (lambda: Layout.from_ascii("0 T\n. x"), "unknown symbol"),
    ],
)
def test_invalid_layouts_are_rejected(build: Callable[[], Layout], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        build()


def test_drift_rejects_a_bad_n_moved() -> None:
    with pytest.raises(ValueError, match="n_moved"):
        DriftObstacles(n_moved=0)


def test_impossible_draws_fail_clearly_instead_of_looping_forever() -> None:
    # 3×3 grid, 2 agents, 6 obstacles: the target is the only free cell left, so a path needs
    # the two starts to share a neighbour. Take a run whose starts are 3+ steps apart.
    spec = next(
        spec
        for spec in (LayoutSpec(seed, 3, 2, 6) for seed in range(100))
        if abs(spec.starts[0][0] - spec.starts[1][0]) + abs(spec.starts[0][1] - spec.starts[1][1])
        >= 3
    )
    with pytest.raises(RuntimeError, match="n_obstacles=6"):
        FullResample().layout(0, spec)
