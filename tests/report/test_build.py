"""build_report and `d2cbrl report`: every file named after the paper's, valid, and indexed."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from d2cbrl.cli import main
from d2cbrl.report import build_report
from report.synthetic_results import base_config, write_run

TABLES = ("table1", "table1_claims", "table2", "table2_claims", "fig5_table", "fig5_claims")
TABLES += ("fig5_levels",)  # exp1-nocoords is exp2's setting at δ⁰ = 0.1
TABLES += ("fig6_table", "fig6_claims")
FIGURES = ("fig3a", "fig3b", "fig4a", "fig4b", "fig5a", "fig5b", "fig6a", "fig6b")
# Every experiment: adaptation after each shift, and recovery per shift (beyond the paper)
SLUGS = ("exp1_coords", "exp1_nocoords", "exp2", "exp3")
TABLES += tuple(f"{slug}_adaptation" for slug in SLUGS)
FIGURES += tuple(f"{slug}_recovery" for slug in SLUGS)


def test_every_table_and_figure_is_written(built: tuple[Path, list[Path]]) -> None:
    out, paths = built
    expected = {f"{t}.{ext}" for t in TABLES for ext in ("md", "csv", "tex")}
    expected |= {f"{f}.{ext}" for f in FIGURES for ext in ("png", "pdf")}
    expected |= {"report.md", "readme_tables.md"}
    assert {p.name for p in paths} == expected
    assert paths[-1] == out / "report.md"
    assert {p.name for p in out.iterdir()} == expected  # and nothing else (no temp files)


@pytest.mark.parametrize("name", FIGURES)
def test_figures_are_valid_png_and_pdf(built: tuple[Path, list[Path]], name: str) -> None:
    out, _ = built
    with Image.open(out / f"{name}.png") as image:
        image.verify()
    with Image.open(out / f"{name}.png") as image:
        assert image.format == "PNG"
        width, height = image.size
        assert 900 <= width <= 2500 and 400 <= height <= 1200  # ~150 dpi, a few inches
        pixels = image.convert("L").getextrema()
        assert pixels[0] < 60 and pixels[1] > 240  # drawn: dark text on a white ground
    pdf = (out / f"{name}.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and pdf.rstrip().endswith(b"%%EOF")
    assert b"CreationDate" not in pdf  # reproducible bytes


def test_report_md_indexes_what_was_found(built: tuple[Path, list[Path]]) -> None:
    out, _ = built
    text = (out / "report.md").read_text()
    found = {
        m.group(1): m.group(0)
        for m in re.finditer(r"^\| `([\w-]+)` \|.*\|$", text, flags=re.MULTILINE)
    }
    assert set(found) == {"exp1-coords", "exp1-nocoords", "exp2", "exp3"}
    cells = [c.strip() for c in found["exp1-nocoords"].strip("|").split("|")]
    # Experiment | Reproduces | Profile | Conditions | Finished | Skipped | Unreadable | … | Seeds
    assert cells[1:6] == ["Table II and Fig. 4", "smoke", "3", "6", "1"]
    assert cells[-1] == "0, 1"
    assert "Skipped 1 unfinished run(s)" in text
    assert "1 run(s) listed in sweep.json have not started" in text
    assert "Profile unknown (no sweep.json)" in text  # exp3
    for name in FIGURES:
        assert f"]({name}.png)" in text and f"]({name}.pdf)" in text
    for link in re.findall(r"\]\(([^)]+)\)", text):
        assert (out / link).is_file(), link
    assert re.search(r"^\| Avg Reward +\| IDQN +\| +2 \|", text, re.MULTILINE)  # tables inline


def test_an_unknown_experiment_gets_a_summary_table_and_curves(tmp_path: Path) -> None:
    for seed in (0, 1):
        write_run(tmp_path / "my runs", base_config(algo="idqn", seed=seed))
    paths = build_report(tmp_path, tmp_path / "out")
    assert {p.name for p in paths} == {
        "my_runs_table.md",
        "my_runs_table.csv",
        "my_runs_table.tex",
        "my_runs_adaptation.md",
        "my_runs_adaptation.csv",
        "my_runs_adaptation.tex",
        "my_runs_recovery.png",
        "my_runs_recovery.pdf",
        "my_runs_reward.png",
        "my_runs_reward.pdf",
        "my_runs_steps.png",
        "my_runs_steps.pdf",
        "report.md",
    }
    text = (tmp_path / "out" / "my_runs_table.md").read_text()
    assert "Stored Cases (per agent)" in text and "Stored Cases (team)" in text


def test_a_heatmap_with_missing_cells_is_still_drawn(tmp_path: Path) -> None:
    for n, sharing in ((2, True), (4, False)):  # two of the four (N, sharing) cells
        write_run(
            tmp_path / "exp3",
            base_config(
                sharing=sharing, **{"env.n_agents": n, "env.grid_size": 10, "env.n_obstacles": 5}
            ),
        )
    build_report(tmp_path, tmp_path / "out")
    table = (tmp_path / "out" / "fig6_table.md").read_text()
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in table.splitlines()[2:6]]
    assert ["2", "10", "1 / 0"] in [c[:3] for c in cells]
    assert ["4", "10", "0 / 1"] in [c[:3] for c in cells]
    with Image.open(tmp_path / "out" / "fig6a.png") as image:
        assert image.size[0] > 500


def test_out_dir_that_is_a_file_is_a_value_error(results_dir: Path, tmp_path: Path) -> None:
    (tmp_path / "file").write_text("")
    with pytest.raises(ValueError, match="not a folder"):
        build_report(results_dir, tmp_path / "file", figures_too=False)


def test_cli_writes_the_report_and_prints_the_paths(
    results_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cli"
    assert main(["report", str(results_dir), "--out", str(out), "--no-figures"]) == 0
    captured = capsys.readouterr()
    printed = captured.out.split()
    assert printed[-1] == str(out / "report.md")
    assert {Path(p).name for p in printed} == {p.name for p in out.iterdir()}
    assert "unfinished" in captured.err  # the skipped run is said aloud


def test_cli_default_out_is_results_report(tmp_path: Path) -> None:
    write_run(tmp_path / "exp2", base_config(seed=0))
    assert main(["report", str(tmp_path), "--no-figures"]) == 0
    assert (tmp_path / "report" / "fig5_table.md").is_file()
    assert main(["report", str(tmp_path), "--no-figures"]) == 0  # its own output is no experiment


def test_cli_errors_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as error:
        main(["report", str(tmp_path / "missing")])
    assert error.value.code == 2
    assert "does not exist" in capsys.readouterr().err
    with pytest.raises(SystemExit) as error:
        main(["report", str(tmp_path)])  # exists, holds nothing
    assert error.value.code == 2
    assert "no finished run" in capsys.readouterr().err


def test_cli_help() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "d2cbrl.cli", "report", "--help"], capture_output=True, text=True
    )
    assert result.returncode == 0
    assert "usage: d2cbrl report" in result.stdout
    assert "--out" in result.stdout and "RESULTS/report" in result.stdout


def test_cli_names_bad_files_skips_their_runs_and_goes_on(
    results_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    copy = tmp_path / "results"
    shutil.copytree(results_dir / "exp1-coords", copy / "exp1-coords")
    runs = sorted(p.parent for p in (copy / "exp1-coords").glob("*/summary.json"))
    episodes = runs[0] / "episodes.csv"
    episodes.write_bytes(episodes.read_bytes()[:-7])  # truncated inside its last row
    (runs[1] / "summary.json").write_text("{not json")
    (runs[2] / "config.json").write_text('{"run_id": "x", "config": {"env": {"wind": 1}}}')
    out = tmp_path / "out"
    assert main(["report", str(copy), "--out", str(out), "--no-figures"]) == 0
    err = capsys.readouterr().err
    for path, why in (
        (episodes, "ends in a partial line"),
        (runs[1] / "summary.json", "is not valid JSON"),
        (runs[2] / "config.json", "unknown config field env.wind"),
    ):
        (line,) = [line for line in err.splitlines() if str(path) in line]
        assert line.startswith(f"warning: skipped run {path.parent}: ") and why in line
    rows = _table_rows(out / "table1.md")
    assert sum(r[2] == "1" for r in rows) == 3 * 5  # 3 damaged of 6: one seed left each ...
    assert sum(r[2] == "2" for r in rows) == 0  # ... in every cell
    assert "unreadable" in (out / "report.md").read_text()


def _table_rows(path: Path) -> list[list[str]]:
    lines = [line for line in path.read_text().splitlines() if line.startswith("|")]
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in lines[2:]]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--bogus"], "unrecognized arguments: --bogus"),
        ([], "does not exist"),
        (["--out"], "expected one argument"),
    ],
)
def test_cli_errors_name_the_subcommand(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    with pytest.raises(SystemExit) as error:
        main(["report", str(tmp_path / "missing"), *argv])
    assert error.value.code == 2
    err = capsys.readouterr().err
    assert "d2cbrl report: error: " in err and message in err


def test_cli_an_unwritable_output_is_an_error_not_a_traceback(
    results_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "file").write_text("")
    with pytest.raises(SystemExit) as error:
        main(["report", str(results_dir), "--out", str(tmp_path / "file" / "sub"), "--no-figures"])
    assert error.value.code == 2
    assert "d2cbrl report: error: " in capsys.readouterr().err
