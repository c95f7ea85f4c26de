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
and ``exp-sharing-poi-<profile>`` for its probabilities of improvement, and
``timings-<profile>`` for the training times (:mod:`.timing`) where the folder has them.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence

from d2cbrl.report import tables, timing
from d2cbrl.report.conditions import ExperimentResults
from d2cbrl.report.tables import Table

__all__ = ["blocks", "blocks_in", "render", "replace_blocks"]

#: The studies beyond the paper that the README shows, in its order.
STUDIES = ("exp-sharing", "exp-comm", "exp-memory", "exp-scale", "exp-shifts")

#: Experiments 2 and 3: the README key of their figure, and the table and claims behind it.
_FIGURE_TABLES: tuple[
    tuple[str, str, tuple[tuple[str, Callable[[ExperimentResults], Table]], ...]], ...
] = (
    ("exp2", "fig5", (("fig5_table", tables.fig5_table), ("fig5_claims", tables.fig5_claims))),
    ("exp3", "fig6", (("fig6_table", tables.fig6_table), ("fig6_claims", tables.fig6_claims))),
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
        table = tables.readme_exp1_table(coords, nocoords)
        found[f"exp1{suffix}"] = tables.render_markdown(table, title=False)
        for experiment, name in ((coords, "table1"), (nocoords, "table2")):
            if experiment is not None:  # the paper's claims about Table I / II, with our CIs
                claims = tables.claims_table(experiment, name, "")
                found[f"{name}-claims{suffix}"] = tables.render_markdown(claims, title=False)
    for name, figure, made_by in _FIGURE_TABLES:  # Figs. 5–6 as numbers, and their claims
        shown = by_name.get(name)
        if shown is not None:
            suffix = _suffix([shown])
            for key, (table_name, make) in zip((figure, f"{figure}-claims"), made_by, strict=True):
                made = built.get(table_name)
                found[f"{key}{suffix}"] = tables.render_markdown(
                    make(shown) if made is None else made, title=False
                )
    exp2 = by_name.get("exp2")
    if exp2 is not None:  # Fig. 5 beside the other δ⁰ of its setting (exp1-nocoords' 0.1)
        levels = built.get("fig5_levels")
        if levels is None:
            levels = tables.decay_levels_table(exp2, experiments)
        if levels is not None:
            found[f"fig5-levels{_suffix([exp2])}"] = tables.render_markdown(levels, title=False)
    for name in STUDIES:  # the studies beyond the paper
        study = by_name.get(name)
        if study is not None:
            key = f"{name}{_suffix([study])}"
            found[key] = tables.render_markdown(tables.readme_study_table(study), title=False)
            if name in tables.IMPROVEMENT_STUDIES:
                poi = built.get(tables.study_improvement_name(name))
                if poi is None:
                    poi = tables.study_improvement_table(study)
                found[f"{name}-poi{_suffix([study])}"] = tables.render_markdown(poi, title=False)
    timed = built.get("timings")
    if timed is None and timing.has_timings(experiments):
        timed = timing.timing_table(experiments)
    if timed is not None:
        found[f"timings{_suffix(list(by_name.values()))}"] = tables.render_markdown(
            timed, title=False
        )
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
