"""The README's results tables, generated: ``readme_tables.md`` holds them between markers.

The README shows each generated table between ``<!-- results:KEY:begin -->`` and
``<!-- results:KEY:end -->`` lines; ``d2cbrl report`` writes the same blocks into
``readme_tables.md``, and a test compares the two byte for byte, so the README's numbers are
what the command makes of the committed results. KEY is ``exp1-<profile>`` (``exp1-quick``
for ``results/quick``; the profile from the experiments' ``sweep.json``) for the results
table, ``table1-claims-<profile>`` / ``table2-claims-<profile>`` for the claims tables,
``fig5-<profile>`` / ``fig5-claims-<profile>`` for Experiment 2's table and claims (Fig. 5),
``fig5-levels-<profile>`` for its δ⁰ beside Experiment 1's (where the folder has both),
``fig6-<profile>`` / ``fig6-claims-<profile>`` for Experiment 3's (Fig. 6),
``<study>-<profile>`` for each study beyond the paper (:data:`STUDIES`; one row per condition)
and ``<study>-poi-<profile>`` for its probabilities of improvement where it has them, a block
per table its page names in :attr:`~d2cbrl.catalog.page.Page.readme_tables`
(``exp_pogema_poi_per_agent`` → ``exp-pogema-poi-per-agent-<profile>``), and
``timings-<profile>`` for the training times (:mod:`.timing`) where the folder has them.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

from d2cbrl.catalog import ALL_EXPERIMENTS, page_of
from d2cbrl.report import page, timing
from d2cbrl.report.conditions import ExperimentResults
from d2cbrl.report.readme_tables import readme_exp1_table, readme_study_table
from d2cbrl.report.table import Table, render_markdown

__all__ = ["blocks", "blocks_in", "render", "replace_blocks"]

#: The studies beyond the paper that the README shows (those whose page declares a README
#: table), in the catalog's order.
STUDIES = tuple(
    name
    for name, e in ALL_EXPERIMENTS.items()
    if e.page is not None and e.page.readme_metrics is not None
)

#: Experiments 2 and 3: the README key of their figure, and the tables behind it.
_FIGURE_TABLES: tuple[tuple[str, str, tuple[str, str]], ...] = (
    ("exp2", "fig5", ("fig5_table", "fig5_claims")),
    ("exp3", "fig6", ("fig6_table", "fig6_claims")),
)

_BLOCK = re.compile(
    r"^<!-- results:(?P<key>[\w.-]+):begin -->\n(?P<body>.*?)^<!-- results:(?P=key):end -->$",
    re.MULTILINE | re.DOTALL,
)


def blocks(
    experiments: Sequence[ExperimentResults], built: Mapping[str, Table] | None = None
) -> dict[str, str]:
    """KEY → the Markdown the README shows between that key's markers (exp1's, exp2's and
    exp3's tables, the studies' tables, and the timing table where a folder has ``timings.csv``;
    empty when there is none of them). ``built``: tables the caller has made already, by table
    name (the report makes ``timings``, ``fig5_*`` and the studies' ``<exp>_poi``), so that
    none is computed twice."""
    built = {} if built is None else built
    by_name = {e.name: e for e in experiments if e.conditions}
    found: dict[str, str] = {}
    coords, nocoords = by_name.get("exp1-coords"), by_name.get("exp1-nocoords")
    if coords is not None or nocoords is not None:
        suffix = _suffix([e for e in (coords, nocoords) if e is not None])
        table = readme_exp1_table(coords, nocoords)
        found[f"exp1{suffix}"] = render_markdown(table, title=False)
        for experiment, name in ((coords, "table1"), (nocoords, "table2")):
            if experiment is not None:  # the paper's claims about Table I / II, with our CIs
                claims = page.table(experiment, f"{name}_claims")
                assert claims is not None  # a claims table always has its rows
                found[f"{name}-claims{suffix}"] = render_markdown(claims, title=False)
    for name, figure, made_by in _FIGURE_TABLES:  # Figs. 5–6 as numbers, and their claims
        shown = by_name.get(name)
        if shown is not None:
            suffix = _suffix([shown])
            for key, table_name in zip((figure, f"{figure}-claims"), made_by, strict=True):
                made = built.get(table_name) or page.table(shown, table_name)
                assert made is not None  # Figs. 5–6's tables always have their rows
                found[f"{key}{suffix}"] = render_markdown(made, title=False)
    exp2 = by_name.get("exp2")
    if exp2 is not None:  # Fig. 5 beside the other δ⁰ of its setting (exp1-nocoords' 0.1)
        levels = built.get("fig5_levels")
        if levels is None:
            levels = page.table(exp2, "fig5_levels", experiments)
        if levels is not None:
            found[f"fig5-levels{_suffix([exp2])}"] = render_markdown(levels, title=False)
    for name in STUDIES:  # the studies beyond the paper
        study, declared = by_name.get(name), page_of(name)
        if study is not None and declared is not None:
            key = f"{name}{_suffix([study])}"
            table = readme_study_table(study, declared.readme_metrics or ())
            found[key] = render_markdown(table, title=False)
            improvement = page.improvement_entry(declared)
            if improvement is not None:
                poi = built.get(improvement.name) or page.table(study, improvement.name)
                assert poi is not None  # a probability-of-improvement table always has rows
                found[f"{name}-poi{_suffix([study])}"] = render_markdown(poi, title=False)
            for table_name in declared.readme_tables:  # the tables a README quotes whole
                made = built.get(table_name) or page.table(study, table_name)
                if made is not None:
                    key = f"{table_name.replace('_', '-')}{_suffix([study])}"
                    found[key] = render_markdown(made, title=False)
    timed = built.get("timings")
    if timed is None and timing.has_timings(experiments):
        timed = timing.timing_table(experiments)
    if timed is not None:
        found[f"timings{_suffix(list(by_name.values()))}"] = render_markdown(timed, title=False)
    return found


def _suffix(experiments: Sequence[ExperimentResults]) -> str:
    """``-<profile>`` when the experiments share one known profile, else empty."""
    profiles = {e.profile for e in experiments}
    return "" if len(profiles) != 1 or None in profiles else f"-{profiles.pop()}"


def render(found: dict[str, str]) -> str:
    """The blocks with their markers, as ``readme_tables.md`` holds them."""
    return "\n".join(
        f"<!-- results:{key}:begin -->\n{body}<!-- results:{key}:end -->\n"
        for key, body in found.items()
    )


def blocks_in(text: str) -> dict[str, str]:
    """KEY → body of every marked block in ``text`` (a README, or ``readme_tables.md``)."""
    return {m["key"]: m["body"] for m in _BLOCK.finditer(text)}


def replace_blocks(text: str, found: dict[str, str]) -> str:
    """``text`` with the body of each block in ``found`` replaced (others left as they are)."""
    return _BLOCK.sub(
        lambda m: render({m["key"]: found[m["key"]]}).rstrip("\n") if m["key"] in found else m[0],
        text,
    )
