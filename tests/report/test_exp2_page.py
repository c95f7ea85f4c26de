"""The Experiment 2 page says it holds the paper's 15 seeds per cell only when the Seeds column
of Fig. 5's table says so for every row; short of that it points to the command that adds the
rest. Rendered from a copy of the committed report, with one row's seeds set by hand."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from d2cbrl.report.pages import render_page
from report.table_edits import edit_row

ROOT = Path(__file__).resolve().parents[2]
TEMPLATE = ROOT / "docs" / "templates" / "results" / "paper" / "exp2.md"
REPORT = ROOT / "results" / "paper" / "report"
COMPLETE = "all 15 are committed for every cell"
SHORT = "the column Seeds of each table says how many are committed"


def _render(tmp_path: Path, seeds: int) -> str:
    """The page with the seeds of one row (reward, DQN_Sh(CBR), δ⁰ = 0) set to ``seeds``."""
    folder = tmp_path / "report"
    shutil.copytree(REPORT, folder)
    edit_row(folder, "fig5_table.md", "Avg Reward | DQN_Sh(CBR), δ⁰=0", "Seeds", str(seeds))
    return re.sub(r"\s+", " ", render_page(TEMPLATE, folder, "paper"))


def test_fifteen_seeds_in_every_row_is_said_to_be_complete(tmp_path: Path) -> None:
    page = _render(tmp_path, seeds=15)
    assert COMPLETE in page and SHORT not in page


def test_one_row_short_of_fifteen_points_to_the_command(tmp_path: Path) -> None:
    page = _render(tmp_path, seeds=14)
    assert SHORT in page and COMPLETE not in page
    assert "gives the command that adds the rest" in page
