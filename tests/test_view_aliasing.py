"""docs/view_aliasing.py: which cells a case stored elsewhere can be retrieved at, and steer
into an obstacle (the explanation of Experiment 3's stale-case collisions, docs/results/exp3.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import view_aliasing as va

from d2cbrl.env.layouts import Layout

OPEN = """
0 . . . . . .
. . . . . . .
. . . . . . .
. . . . . . .
. . . . . . .
. . . . . . .
. . . . . . T
"""
# The same world after a shift: one obstacle in the middle.
SHIFTED = """
0 . . . . . .
. . . . . . .
. . . . . . .
. . . # . . .
. . . . . . .
. . . . . . .
. . . . . . T
"""


def _flags(source: Layout, query: Layout, view_size: int = 3) -> dict[tuple[int, int], tuple]:
    cells, aliased, prone = va.cell_aliasing(source, query, epsilon_d=1.5, view_size=view_size)
    rows = zip(cells.tolist(), aliased.tolist(), prone.tolist(), strict=True)
    return {(r, c): (a, p) for (r, c), a, p in rows}


def test_a_cell_beside_an_obstacle_is_aliased_with_open_floor_and_collision_prone() -> None:
    layout = Layout.from_ascii(SHIFTED)
    flags = _flags(layout, layout)
    # (2, 3) sees the obstacle below it: one cell from the empty view of, say, (1, 1), where
    # moving down is free, so a case from there can walk it into the obstacle.
    assert flags[(2, 3)] == (True, True)
    # Open floor is aliased with open floor, but every move there is free: nothing to run into.
    assert flags[(1, 1)] == (True, False)
    assert (3, 3) not in flags  # the obstacle is no free cell


def test_a_cell_is_not_its_own_alias() -> None:
    # A 5x5 world seen through a 9x9 view: every cell sees the whole grid from another offset,
    # so no two views are within ε_d; only the cell itself would match its own view.
    layout = Layout.from_ascii("0 . . . .\n. # . . .\n. . . # .\n. . . . .\n. . . . T")
    flags = _flags(layout, layout, view_size=9)
    assert flags and not any(a or p for a, p in flags.values())


def test_after_a_shift_the_old_case_at_the_same_cell_steers_into_the_new_obstacle() -> None:
    before, after = Layout.from_ascii(OPEN), Layout.from_ascii(SHIFTED)
    flags = _flags(before, after)
    assert flags[(2, 3)] == (True, True)
    assert flags[(4, 3)] == (True, True)
    # Without the shift the open world's interior cells are aliased but never prone.
    assert not any(p for _, p in _flags(before, before).values())


def test_obstacle_moves_reads_the_obstacles_around_the_centre_not_the_grid_edge() -> None:
    layout = Layout.from_ascii(SHIFTED)
    cells = np.array([[2, 3], [3, 4], [0, 0]])
    hits = va.obstacle_moves(va.views(layout, cells, view_size=3))
    # up, down, left, right; off the grid (the corner's up and left) is no collision
    assert hits.tolist() == [
        [False, True, False, False],
        [False, False, True, False],
        [False, False, False, False],
    ]


@pytest.mark.slow
def test_the_table_on_the_experiment_3_page_is_what_the_script_prints(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The page template quotes ``python docs/view_aliasing.py`` between markers (~15 s)."""
    template = Path(__file__).resolve().parents[1] / "docs/templates/results/paper/exp3.md"
    text = template.read_text(encoding="utf-8")
    begin, end = "<!-- view-aliasing:begin -->\n", "<!-- view-aliasing:end -->"
    quoted = text[text.index(begin) + len(begin) : text.index(end)]
    va.main()
    assert capsys.readouterr().out == quoted
