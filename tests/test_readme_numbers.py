"""The README's results table, the documentation's results pages and the committed reports are
what `d2cbrl report` makes of the committed results.

Each ``<!-- results:KEY-PROFILE:begin/end -->`` block of the README must equal, byte for byte,
the same block of ``readme_tables.md`` built from ``results/PROFILE/``; each page of
``docs/results/`` rendered from a template in ``docs/templates/results/PROFILE/`` must equal
what ``d2cbrl report results/PROFILE --pages docs/results`` writes; and neither the README nor
a page template types a result by hand. To update them after new results:
``d2cbrl report results/PROFILE --out results/PROFILE/report --pages docs/results`` and paste
the README's block from ``readme_tables.md`` (or use ``d2cbrl.report.readme.replace_blocks``).
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from d2cbrl.report import build_report, figures, page, pages, readme
from d2cbrl.report.conditions import load_experiment
from d2cbrl.report.readme_tables import readme_exp1_table
from d2cbrl.report.table import render_markdown
from report.synthetic_results import make_results

ROOT = Path(__file__).resolve().parents[1]
README_BLOCKS = readme.blocks_in((ROOT / "README.md").read_text(encoding="utf-8"))


TEMPLATES = ROOT / "docs" / "templates" / "results"
PAGES = ROOT / "docs" / "results"
TEMPLATED = sorted(
    (path.parent.name, path.name) for path in TEMPLATES.glob("*/*.md")
)  # (profile, page)


def test_the_readme_marks_its_results_tables() -> None:
    """What the first command makes (quick Experiment 1), the paper-size verdict, and case
    sharing on POGEMA's maps with per-agent goals."""
    assert list(README_BLOCKS) == ["exp1-quick", "exp1-paper", "exp-pogema-poi-per-agent-quick"]
    assert all(README_BLOCKS[key].startswith("| algorithm") for key in ("exp1-quick", "exp1-paper"))
    assert README_BLOCKS["exp-pogema-poi-per-agent-quick"].startswith("| Setting")


def _undrawn_figure(make: Callable[[], Figure], out_dir: Path, name: str) -> list[Path]:
    """:func:`figures.write_figure` without the drawing (most of a report's time): ``make()``
    still runs on the committed results, and empty files take the figure's names, which is
    all these tests compare (a figure's bytes depend on matplotlib's version; drawing is
    tested on synthetic results in tests/report)."""
    make()
    paths = [Path(out_dir) / f"{name}.{suffix}" for suffix in ("png", "pdf")]
    for path in paths:
        path.write_bytes(b"")
    return paths


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], Path]:
    """``built(profile)``: the folder of ``d2cbrl report results/<profile>`` run from the
    repository's root (so that ``report.md`` names ``results/<profile>`` as a committed report
    does), its figures made but not drawn, built once per profile for every test of this
    module."""
    done: dict[str, Path] = {}

    def get(profile: str) -> Path:
        if profile not in done:
            out = tmp_path_factory.mktemp(f"report-{profile}")
            here = os.getcwd()
            os.chdir(ROOT)
            try:
                with pytest.MonkeyPatch.context() as patch:
                    patch.setattr(figures, "write_figure", _undrawn_figure)
                    build_report(Path("results") / profile, out)
            finally:
                os.chdir(here)
            done[profile] = out
        return done[profile]

    return get


@pytest.mark.parametrize("key", sorted(README_BLOCKS))
def test_readme_table_is_what_report_makes_of_the_committed_results(
    key: str, built: Callable[[str], Path]
) -> None:
    profile = key.rsplit("-", 1)[-1]  # exp1-quick, table2-claims-paper
    folder = ROOT / "results" / profile
    assert folder.is_dir(), f"{folder.relative_to(ROOT)}/ must be committed: the README quotes it"
    generated = readme.blocks_in((built(profile) / "readme_tables.md").read_text("utf-8"))
    assert generated[key] == README_BLOCKS[key], (
        f"README.md's {key} table differs from `d2cbrl report {folder.relative_to(ROOT)}`'s "
        f"readme_tables.md: paste the generated block into the README"
    )


def test_readme_tables_md_holds_the_exp1_table_between_markers(tmp_path: Path) -> None:
    results = make_results(tmp_path / "results")
    build_report(results, tmp_path / "out", figures_too=False)
    text = (tmp_path / "out" / "readme_tables.md").read_text(encoding="utf-8")
    assert text.startswith("<!-- results:exp1-smoke:begin -->\n")  # sweep.json's profile
    found = readme.blocks_in(text)
    assert list(found) == [
        "exp1-smoke",
        "table1-claims-smoke",
        "table2-claims-smoke",
        "fig5-smoke",
        "fig5-claims-smoke",
        "fig6",  # exp3 of the synthetic results has no sweep.json: no profile
        "fig6-claims",
        "fig5-levels-smoke",
    ]
    exp2 = load_experiment(results / "exp2")
    fig5, fig5_claims = page.table(exp2, "fig5_table"), page.table(exp2, "fig5_claims")
    assert fig5 is not None and fig5_claims is not None
    assert found["fig5-smoke"] == render_markdown(fig5, title=False)
    assert found["fig5-claims-smoke"] == render_markdown(fig5_claims, title=False)
    assert "| Stored Cases (team)" in found["fig5-smoke"]
    body = found["exp1-smoke"]
    coords = load_experiment(results / "exp1-coords")
    nocoords = load_experiment(results / "exp1-nocoords")
    assert body == render_markdown(readme_exp1_table(coords, nocoords), title=False)
    claims = page.table(nocoords, "table2_claims")
    assert claims is not None
    assert found["table2-claims-smoke"] == render_markdown(claims, title=False)
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in body.splitlines()[2:]]
    assert [r[0] for r in rows] == ["IDQN", "DQN_Sh(CBR)", "D²CBRL-DQN"]
    d2 = coords.conditions[-1]
    success = [100 * run.summary["success_rate"] for run in d2.runs]
    assert rows[2][1] == f"{np.mean(success):.1f} ± {np.std(success, ddof=1):.1f}"
    assert rows[2][3] == "74.34, 96.34" and rows[0][6] == "10.71, -1341.47"  # the paper's


def test_replace_blocks_puts_the_generated_table_into_a_readme() -> None:
    text = "intro\n<!-- results:exp1-quick:begin -->\nold\n<!-- results:exp1-quick:end -->\nend\n"
    updated = readme.replace_blocks(text, {"exp1-quick": "| new |\n"})
    assert updated == text.replace("old\n", "| new |\n")
    assert readme.blocks_in(updated) == {"exp1-quick": "| new |\n"}
    assert readme.replace_blocks(text, {"other": "x\n"}) == text


COMMITTED_REPORTS = sorted(
    p.parent.parent.name for p in (ROOT / "results").glob("*/report/report.md")
)


def test_the_paper_results_have_a_committed_report() -> None:
    assert "paper" in COMMITTED_REPORTS


@pytest.mark.parametrize("profile", COMMITTED_REPORTS)
def test_a_committed_report_is_what_report_makes_of_the_committed_results(
    profile: str, built: Callable[[str], Path]
) -> None:
    """``d2cbrl report results/P --out results/P/report`` gives the committed tables and
    ``report.md`` byte for byte (figures: same content, but their bytes depend on matplotlib's
    version, so only their names are compared)."""
    committed = ROOT / "results" / profile / "report"
    made = built(profile)
    names = sorted(p.name for p in committed.iterdir())
    assert names == sorted(p.name for p in made.iterdir()), (
        f"results/{profile}/report holds other files than the report makes: rebuild it"
    )
    for name in names:
        if name.endswith((".md", ".csv", ".tex")):
            assert (made / name).read_bytes() == (committed / name).read_bytes(), (
                f"results/{profile}/report/{name} differs from what `d2cbrl report "
                f"results/{profile} --out results/{profile}/report` makes: rebuild it"
            )


def test_every_experiment_of_the_committed_results_has_a_page() -> None:
    names = {page for _, page in TEMPLATED}
    assert {"exp1.md", "exp2.md", "exp3.md", "readings.md"} <= names
    assert {f"{study}.md" for study in readme.STUDIES} <= names
    assert len(names) == len(TEMPLATED), "two profiles' templates write the same page"


@pytest.mark.parametrize(("profile", "page"), TEMPLATED)
def test_a_results_page_is_what_report_makes_of_the_committed_results(
    profile: str, page: str, built: Callable[[str], Path], tmp_path: Path
) -> None:
    made = pages.write_pages(built(profile), TEMPLATES, tmp_path, profile)
    assert tmp_path / page in made
    committed = PAGES / page
    assert committed.is_file(), f"docs/results/{page} is missing: run d2cbrl report --pages"
    assert (tmp_path / page).read_text("utf-8") == committed.read_text("utf-8"), (
        f"docs/results/{page} differs from what `d2cbrl report results/{profile} --pages "
        f"docs/results` makes of the committed runs: rebuild it"
    )


def test_every_generated_page_has_its_template() -> None:
    generated = sorted(
        path.name
        for path in PAGES.glob("*.md")
        if path.read_text("utf-8").startswith(pages.HEADER.split("{", 1)[0])
    )
    assert generated == sorted(page for _, page in TEMPLATED)


#: Values of parameters (ε_d, δ⁰, drop rates, …), not results: prose may type them.
PARAMETERS = {"0.01", "0.1", "0.25", "0.3", "0.5", "0.75", "0.8", "1.0", "1.5", "2.5"}
_NOT_PROSE = re.compile(
    r"```.*?```|`[^`\n]*`|\{\{.*?\}\}|\{%.*?%\}|"
    r"<!-- (?P<key>[\w:.-]+):begin -->.*?<!-- (?P=key):end -->",
    re.DOTALL,
)


@pytest.mark.parametrize(
    "path", [ROOT / "README.md", *sorted(TEMPLATES.glob("*/*.md"))], ids=lambda p: p.name
)
def test_prose_types_no_result_by_hand(path: Path) -> None:
    """Every decimal in the README's and the page templates' prose is a parameter's value;
    a result comes from a generated block or a ``{{ … }}`` cell of a report table."""
    # (the view-aliasing block of exp3.md is docs/view_aliasing.py's output, checked by its test)
    prose = _NOT_PROSE.sub("", path.read_text("utf-8"))
    typed = sorted(set(re.findall(r"(?<![\w.])\d+\.\d+(?![\w.])", prose)) - PARAMETERS)
    assert typed == [], f"{path.relative_to(ROOT)} types these numbers by hand: {typed}"
