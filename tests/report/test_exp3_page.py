"""The paper profile's Experiment 3 page: its readings are computed from the tables, so new
seeds change its words, and only its interpretations stop the page when they no longer hold.

Each test renders the repository's template from a copy of the committed paper report in
which a few cells are edited as a later seed could change them.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from d2cbrl.report.pages import PageError, render_page
from report.table_edits import edit_row

ROOT = Path(__file__).resolve().parents[2]
TEMPLATE = ROOT / "docs" / "templates" / "results" / "paper" / "exp3.md"
REPORT = ROOT / "results" / "paper" / "report"
FILES = ("fig6_table.md", "fig6_claims.md", "exp3_adaptation.md", "exp3_stale_cases.md")


def _report(tmp_path: Path) -> Path:
    """The committed report's Experiment 3 files, with every cell a reading rests on set to
    a known baseline (one seed; sharing gains from N = 4 on, not with N = 2; stale-case
    collisions on 25 × 25 only), so that the tests do not depend on the seeds committed."""
    folder = tmp_path / "report"
    folder.mkdir(parents=True)
    for name in (*FILES, "fig6a.png", "fig6b.png"):
        shutil.copy(REPORT / name, folder / name)
    for n in ("2", "4", "6", "8"):
        for g in ("10", "15", "20", "25"):
            edit_row(folder, "fig6_table.md", f"{n} | {g}", "Seeds (with / without)", "1 / 1")
            _success_gain(folder, n, g, "+0.50 (1 seed)" if n == "2" else "+3.00 (1 seed)")
            edit_row(
                folder, "fig6_table.md", f"{n} | {g}", "Reward gain [95 % CI]", "+10.00 (1 seed)"
            )
            for label, recovery in (
                (f"D²CBRL-DQN, N={n}, G={g}", 20 if n == "2" else 10),
                (f"D²CBRL-DQN (no sharing), N={n}, G={g}", 15),
            ):
                edit_row(
                    folder, "exp3_adaptation.md", label, "Recovery (episodes)", f"{recovery}.0"
                )
                edit_row(
                    folder,
                    "exp3_adaptation.md",
                    label,
                    "From cases (%)",
                    "50.0" if g == "25" else "0.0",
                )
    return folder


def _render(folder: Path) -> str:
    return re.sub(r"\s+", " ", render_page(TEMPLATE, folder, "paper"))


def _success_gain(folder: Path, n: str, g: str, value: str) -> None:
    edit_row(folder, "fig6_table.md", f"{n} | {g}", "Success gain (pp) [95 % CI]", value)


def test_a_cell_that_turns_is_named_instead_of_stopping_the_page(tmp_path: Path) -> None:
    folder = _report(tmp_path)
    before = _render(folder)
    _success_gain(folder, "4", "10", "-1.92 [-3.00, +1.00]")
    edit_row(folder, "fig6_table.md", "4 | 10", "Reward gain [95 % CI]", "+31.20 [+5.00, +50.00]")
    edit_row(folder, "fig6_table.md", "4 | 10", "Seeds (with / without)", "3 / 3")
    edit_row(folder, "fig6_table.md", "8 | 20", "Seeds (with / without)", "2 / 2")
    after = _render(folder)
    assert "success gain is positive in all twelve cells" in before
    assert "success gain is positive in 11 of the twelve cells (not N = 4 on 10 × 10)" in after
    assert "One seed each" in before and "One seed each" not in after
    assert "The cells hold 1 to 3 seeds each" in after
    # the one cell with three seeds: its success CI straddles zero, its reward CI does not
    assert "the one cell with three seeds or more also has its own paired CI" in after
    assert (
        "above zero for the success rate in 0 of 1 and for reward in 1 of 1 (N = 4 on 10 × 10);"
        " the other CIs span zero." in after
    )


def test_a_cell_whose_gain_ci_lies_below_zero_is_named_as_sharing_worse(tmp_path: Path) -> None:
    folder = _report(tmp_path)
    for n, g in (("2", "15"), ("6", "15")):
        edit_row(folder, "fig6_table.md", f"{n} | {g}", "Seeds (with / without)", "3 / 3")
    _success_gain(folder, "2", "15", "-0.83 [-1.50, -0.33]")
    edit_row(folder, "fig6_table.md", "2 | 15", "Reward gain [95 % CI]", "-1.51 [-7.06, +5.97]")
    _success_gain(folder, "6", "15", "+4.54 [+2.39, +8.50]")
    edit_row(folder, "fig6_table.md", "6 | 15", "Reward gain [95 % CI]", "-9.00 [-20.00, -1.00]")
    page = _render(folder)
    assert (
        "above zero for the success rate in 1 of 2 (N = 6 on 15 × 15) and for reward in 0 of 2;"
        " below zero — sharing worse — for the success rate in N = 2 on 15 × 15"
        " (-0.83 [-1.50, -0.33] pp) and for reward in N = 6 on 15 × 15 (-9.00 [-20.00, -1.00]);"
        " the other CIs span zero." in page
    )
    # every CI decided: nothing is left to span zero
    edit_row(folder, "fig6_table.md", "2 | 15", "Reward gain [95 % CI]", "+3.00 [+1.00, +5.00]")
    assert "the other CIs span zero" not in _render(folder)


def test_a_reward_exception_is_named_with_its_paired_gain(tmp_path: Path) -> None:
    # sharing's mean reward is higher over its two seeds, but lower on the one seed both share
    folder = _report(tmp_path)
    assert "and the reward gain in 12 of them." in _render(folder)
    edit_row(folder, "fig6_table.md", "6 | 10", "Seeds (with / without)", "2 / 1")
    edit_row(folder, "fig6_table.md", "6 | 10", "Avg Reward, sharing", "-56.52 ± 19.1")
    edit_row(folder, "fig6_table.md", "6 | 10", "Avg Reward, no sharing", "-64.03")
    edit_row(folder, "fig6_table.md", "6 | 10", "Reward gain [95 % CI]", "-6.02 (1 seed)")
    page = _render(folder)
    assert (
        "the reward gain in 11 of them; the exception is N = 6 on 10 × 10 (-6.02 (1 seed))." in page
    )


def test_collisions_on_a_case_below_25_by_25_are_counted_and_named(tmp_path: Path) -> None:
    folder = _report(tmp_path)
    before = _render(folder)
    edit_row(
        folder, "exp3_adaptation.md", "D²CBRL-DQN (no sharing), N=6, G=15", "From cases (%)", "12.0"
    )
    after = _render(folder)
    assert "none of the 24 conditions (N, G, sharing or not) with G ≤ 20" in before
    assert (
        "only 1 of the 24 conditions (N, G, sharing or not) with G ≤ 20 "
        "(N = 6 on 15 × 15 without)" in after
    )


def test_an_interpretation_that_no_longer_holds_stops_the_page(tmp_path: Path) -> None:
    folder = _report(tmp_path)
    for g in ("10", "15", "20"):  # sharing loses on three of N = 4's grids: 9 of 12 left
        _success_gain(folder, "4", g, "-1.00 (1 seed)")
    ten_left = _report(tmp_path / "ok")
    _success_gain(ten_left, "4", "10", "-1.00 (1 seed)")
    _success_gain(ten_left, "4", "15", "-1.00 (1 seed)")
    assert "10 of the twelve cells" in _render(ten_left)  # 10 of 12 still reads as helping
    with pytest.raises(PageError, match="sharing helps from four agents on, not with two"):
        render_page(TEMPLATE, folder, "paper")
