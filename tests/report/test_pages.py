"""The results pages: templates rendered from a report folder's files (``d2cbrl.report.pages``)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from d2cbrl.cli import main
from d2cbrl.report import build_report, pages
from d2cbrl.report.pages import PageError, ReportTable
from report.synthetic_results import make_results

GROUPED = """### A grouped table

| Metric   | Condition   |   Seeds | Ours   |
|:---------|:------------|--------:|:-------|
| Reward   | IDQN        |       2 | -80.1  |
|          | D²CBRL-DQN  |       2 | -40.2  |
| Success  | IDQN        |       2 | 40.0   |
|          | D²CBRL-DQN  |       2 | 65.5   |

Ours: mean ± std.
Second note.
### Another heading
| not | this one |
"""


def test_a_cell_is_found_by_its_row_and_column_blank_cells_continuing_the_row_above() -> None:
    table = ReportTable.parse("t", GROUPED)
    assert table.cell(["Success", "D²CBRL-DQN"], "Ours") == "65.5"
    assert table.cell(["Reward", "IDQN"], "Seeds") == "2"
    # "Reward" alone matches two rows once the blank cell is filled: ambiguous is an error
    with pytest.raises(PageError, match="2 row"):
        table.cell("Reward", "Ours")


def test_a_missing_row_or_column_is_an_error_naming_it() -> None:
    table = ReportTable.parse("t", GROUPED)
    with pytest.raises(PageError, match="no column 'Paper'"):
        table.cell(["Reward", "IDQN"], "Paper")
    with pytest.raises(PageError, match=r"no row\(s\) \('Steps', 'IDQN'\)"):
        table.cell(["Steps", "IDQN"], "Ours")
    with pytest.raises(PageError, match="no table"):
        ReportTable.parse("t", "### title only\n")


def test_a_column_is_every_cell_of_it_in_row_order() -> None:
    table = ReportTable.parse("grouped", GROUPED)
    assert table.column("Ours") == ("-80.1", "-40.2", "40.0", "65.5")
    assert table.column("Metric") == ("Reward", "Reward", "Success", "Success")  # blanks filled
    with pytest.raises(PageError, match="no column 'Paper'"):
        table.column("Paper")


@pytest.mark.parametrize(
    ("cell", "value"),
    [("+2.92 (1 seed)", 2.92), ("36.8 ± 8.5", 36.8), ("-80.1", -80.1), (" 13 of 16", 13.0)],
)
def test_number_is_what_a_cell_starts_with(cell: str, value: float) -> None:
    assert pages.number(cell) == value


@pytest.mark.parametrize("cell", ["—", "n/a (< 3 seeds)", "", "ρ = +0.63"])
def test_a_cell_without_a_leading_number_is_an_error(cell: str) -> None:
    with pytest.raises(PageError, match="does not start with a number"):
        pages.number(cell)


def test_a_table_prints_its_title_rows_and_notes_but_not_what_follows() -> None:
    table = ReportTable.parse("t", GROUPED)
    text = str(table)
    assert text.startswith("### A grouped table\n\n| Metric   | Condition")
    assert text.endswith("Ours: mean ± std.\nSecond note.")
    assert "Another heading" not in text and "this one" not in text
    assert table.bare.splitlines()[0].startswith("| Metric") and "note" not in table.bare


def test_claim_ids_number_the_rows_and_name_a_row() -> None:
    table = ReportTable.parse("t", GROUPED, ids="C")
    lines = table.bare.splitlines()
    assert lines[0].startswith("| Id | Metric") and lines[1].startswith("|:---|")
    assert lines[2].startswith("| C-1 | Reward") and lines[5].startswith("| C-4 | ")
    assert table.id(["Success", "IDQN"]) == "C-3"
    with pytest.raises(PageError, match="without ids"):
        ReportTable.parse("t", GROUPED).id("Reward")


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A synthetic results folder (profile ``smoke``) and its report, with figures."""
    root = tmp_path_factory.mktemp("pages")
    results = make_results(root / "results")
    build_report(results, root / "report")
    return results, root / "report"


def _template(folder: Path, name: str, text: str) -> Path:
    (folder / "smoke").mkdir(parents=True, exist_ok=True)
    path = folder / "smoke" / name
    path.write_text(text, encoding="utf-8")
    return path


def test_a_page_takes_its_numbers_from_the_report_files(
    report: tuple[Path, Path], tmp_path: Path
) -> None:
    _, folder = report
    templates = tmp_path / "templates"
    _template(
        templates,
        "exp1.md",
        '{% set t = table("table1_claims", ids="T1") %}\n'
        '{% set e = block("exp1") %}\n'
        'Gain {{ t.cell("Success rate gain, D²CBRL-DQN − IDQN", "Ours") }} '
        '(claim {{ t.id("Success rate gain, D²CBRL-DQN − IDQN") }}); '
        'IDQN {{ e.cell("IDQN", "coords: success %") }} %.\n\n'
        '{{ figure("fig3a", "Fig. 3a") }}\n',
    )
    written = pages.write_pages(folder, templates, tmp_path / "out", "smoke")
    assert written == [tmp_path / "out" / "exp1.md"]
    page = written[0].read_text(encoding="utf-8")
    claims = ReportTable.parse("c", (folder / "table1_claims.md").read_text(encoding="utf-8"))
    gain = claims.cell("Success rate gain, D²CBRL-DQN − IDQN", "Ours")
    assert f"Gain {gain} (claim T1-5);" in page
    assert page.startswith("<!-- Generated by `d2cbrl report RESULTS --pages DIR`")
    assert "![Fig. 3a](smoke/fig3a.png)" in page


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('{{ table("nope") }}', "no nope.md"),
        ('{{ block("exp9") }}', "no block 'exp9-smoke'"),
        ('{{ figure("fig9", "x") }}', "no fig9.png"),
        ("{{ undefined_name }}", "undefined"),
    ],
)
def test_a_template_asking_for_what_the_report_lacks_is_an_error(
    report: tuple[Path, Path], tmp_path: Path, body: str, message: str
) -> None:
    _, folder = report
    _template(tmp_path, "bad.md", body)
    with pytest.raises(PageError, match=message):
        pages.write_pages(folder, tmp_path, tmp_path / "out", "smoke")
    assert not (tmp_path / "out").exists()  # nothing written when one page fails


@pytest.mark.parametrize("holds", [True, False])
def test_prose_guarded_by_expect_is_written_only_while_its_reading_holds(
    report: tuple[Path, Path], tmp_path: Path, holds: bool
) -> None:
    _, folder = report
    claims = ReportTable.parse("c", (folder / "table1_claims.md").read_text(encoding="utf-8"))
    gain = claims.cell("Success rate gain, D²CBRL-DQN − IDQN", "Ours")
    expected = gain if holds else f"not {gain}"
    _template(
        tmp_path,
        "exp1.md",
        '{% set t = table("table1_claims") %}\n'
        f'{{{{ expect(t.cell("Success rate gain, D²CBRL-DQN − IDQN", "Ours") == "{expected}", '
        '"the gain is what it was") }}The gain is what it was.\n',
    )
    if holds:
        (page,) = pages.write_pages(folder, tmp_path, tmp_path / "out", "smoke")
        assert page.read_text(encoding="utf-8").endswith("\nThe gain is what it was.\n")
    else:
        with pytest.raises(PageError, match=r"exp1\.md: its prose says 'the gain is what it was'"):
            pages.write_pages(folder, tmp_path, tmp_path / "out", "smoke")
        assert not (tmp_path / "out").exists()


def test_the_profile_comes_from_the_experiments_sweep_json(
    report: tuple[Path, Path], tmp_path: Path
) -> None:
    results, _ = report
    assert pages.profile_of(results) == "smoke"
    mixed = tmp_path / "mixed"
    for name, profile in (("a", "quick"), ("b", "paper")):
        (mixed / name).mkdir(parents=True)
        (mixed / name / "sweep.json").write_text(json.dumps({"profile": profile}))
    with pytest.raises(PageError, match="one profile"):
        pages.profile_of(mixed)


def test_report_pages_flag_writes_the_pages_of_the_results_profile(
    report: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    results, _ = report
    templates = tmp_path / "templates"
    _template(templates, "p.md", '{{ block("exp1").cell("IDQN", "algorithm") }}\n')
    out = tmp_path / "pages"
    code = main(
        ["report", str(results), "--out", str(tmp_path / "r"), "--no-figures", "--pages",
         str(out), "--templates", str(templates)]
    )  # fmt: skip
    assert code == 0
    assert (out / "p.md").read_text(encoding="utf-8").endswith("\n\nIDQN\n")
    assert str(out / "p.md") in capsys.readouterr().out.splitlines()


def test_report_pages_without_templates_for_the_profile_exits_with_status_2(
    report: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    results, _ = report
    with pytest.raises(SystemExit) as exit_info:
        main(["report", str(results), "--out", str(tmp_path / "r"), "--no-figures",
              "--pages", str(tmp_path / "p"), "--templates", str(tmp_path)])  # fmt: skip
    assert exit_info.value.code == 2
    assert "no page templates for profile 'smoke'" in capsys.readouterr().err
