"""The paper profile's status page: what it says of Experiment 2's seeds is computed from the
report's table of experiments — complete at the paper's 15 seeds per cell, else the command
that continues, and whether every cell has every seed — and of Experiment 3's runs, how many of
the grid its cells make at the seeds it has are still to run.

Each test renders the repository's template from a copy of the committed report's two tables
the page reads, with Experiment 2's row set as a sweep at that point would leave it.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from d2cbrl.report.pages import render_page
from report.table_edits import edit_row

ROOT = Path(__file__).resolve().parents[2]
TEMPLATE = ROOT / "docs" / "templates" / "results" / "paper" / "paper-profile.md"
REPORT = ROOT / "results" / "paper" / "report"
CONTINUE = "d2cbrl sweep exp2 --profile paper --seeds 0 1 2 3 4 5 6 7 8 9 10 11 12 13 14"


def _render(
    tmp_path: Path, finished: int, not_started: int, seeds: int, exp3_finished: int = 69
) -> str:
    """The page with Experiment 2's row of the table of experiments set to ``finished`` runs,
    ``not_started`` runs and seeds ``0 … seeds − 1`` (its four conditions unchanged), and
    Experiment 3's to ``exp3_finished`` runs of its 32 conditions at seeds 0, 1, 2."""
    folder = tmp_path / "report"
    folder.mkdir()
    for name in ("report.md", "timings.md"):
        shutil.copy(REPORT / name, folder / name)
    edit_row(folder, "report.md", "`exp2`", "Finished", str(finished))
    edit_row(folder, "report.md", "`exp2`", "Not started", str(not_started))
    edit_row(folder, "report.md", "`exp2`", "Seeds", ", ".join(str(s) for s in range(seeds)))
    edit_row(folder, "report.md", "`exp3`", "Finished", str(exp3_finished))
    edit_row(folder, "report.md", "`exp3`", "Conditions", "32")
    edit_row(folder, "report.md", "`exp3`", "Seeds", "0, 1, 2")
    return re.sub(r"\s+", " ", render_page(TEMPLATE, folder, "paper"))


def test_fifteen_seeds_in_every_cell_is_complete_and_names_no_command(tmp_path: Path) -> None:
    page = _render(tmp_path, finished=60, not_started=0, seeds=15)
    assert "Experiment 2 holds 60 runs" in page
    assert "(each cell has each of them)" in page
    assert "the paper's 15 per cell, complete" in page
    assert CONTINUE not in page


@pytest.mark.parametrize(
    ("finished", "not_started", "seeds", "every_cell"),
    [
        (56, 4, 14, True),  # fourteen whole seeds: each cell has each, one seed short
        (59, 1, 15, False),  # the fifteenth seed in three cells only
    ],
)
def test_short_of_fifteen_whole_seeds_gives_the_command_that_continues(
    tmp_path: Path, finished: int, not_started: int, seeds: int, every_cell: bool
) -> None:
    page = _render(tmp_path, finished, not_started, seeds)
    assert f"Experiment 2 holds {finished} runs" in page
    assert CONTINUE in page
    assert "complete" not in page.split("Experiment 2 holds")[1].split("Experiment 3 holds")[0]
    assert ("(each cell has each of them)" in page) == every_cell
    assert ("not every cell has every seed" in page) == (not every_cell)


def _exp3_sentence(page: str) -> str:
    return page.split("Experiment 3 holds")[1].split("the paper's 15 seeds")[0]


@pytest.mark.parametrize(("finished", "left"), [(69, 27), (95, 1)])
def test_experiment_3_short_of_its_grid_says_how_many_runs_are_left(
    tmp_path: Path, finished: int, left: int
) -> None:
    page = _render(tmp_path, 60, 0, 15, exp3_finished=finished)
    sentence = _exp3_sentence(page)
    assert f" {finished} of the 96 runs that its 32 (N, G, sharing) cells make" in sentence
    assert f"at seeds 0, 1, 2: {left} are still to run" in sentence
    assert "each cell has each of them" not in sentence


def test_experiment_3_with_every_seed_in_every_cell_has_none_left(tmp_path: Path) -> None:
    sentence = _exp3_sentence(_render(tmp_path, 60, 0, 15, exp3_finished=96))
    assert "96 of the 96 runs" in sentence
    assert "(each cell has each of them)" in sentence
    assert "still to run" not in sentence
