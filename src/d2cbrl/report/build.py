"""``build_report``: a results folder → the paper's tables and figures, and an index.

Each experiment folder found is matched by name to the paper's (docs/design.md#experiments):

=================  ==========================================  ================================
experiment         tables                                      figures
=================  ==========================================  ================================
``exp1-coords``    ``table1`` (Table I), ``table1_claims``     ``fig3a`` reward, ``fig3b`` steps
``exp1-nocoords``  ``table2`` (Table II), ``table2_claims``    ``fig4a``, ``fig4b``
``exp2``           ``fig5_table``, ``fig5_claims``,            ``fig5a`` cases, ``fig5b`` bars
                   ``fig5_levels`` (beside exp1-nocoords' δ⁰)
``exp3``           ``fig6_table``, ``fig6_claims``             ``fig6a`` reward, ``fig6b`` success
``exp-comm``       ``exp_comm_table`` (+ sent bytes)           ``exp_comm_faults`` vs each fault
``exp-memory``     ``exp_memory_table`` (cases, KiB)           ``exp_memory_memory``
``exp-sharing``    ``exp_sharing_coords`` / ``_nocoords``      ``exp_sharing_<coords>_n<N>_reward``
                   (Tables I/II style), ``exp_sharing_poi``    and ``_success`` per setting
                   (P(D²CBRL-DQN > each))
``exp-scale``,     ``<name>_table``, ``<name>_poi`` (per N /   ``<name>_success``, ``_reward``:
``exp-shifts``     per shift schedule, and over all)           a panel per N / shift schedule
anything else      ``<name>_table``                            ``<name>_reward``, ``_steps``
=================  ==========================================  ================================

The studies beyond the paper (:mod:`.studies`) have no paper artefact.
Every experiment also gets ``<name>_adaptation``, adaptation after each shift (recovery,
zero-shot success, AUC20, post-shift collisions and their share from cases), and the figure
``<name>_recovery`` of recovery per shift per condition, and (where a learner has cases)
``<name>_stale_cases``, collisions on a case's action by episode after each shift — beyond the
paper (docs/design.md#adaptation); ``<name>``
is the experiment's id as a file stem (``exp1_coords``).

Tables are written as ``.md``, ``.csv`` and ``.tex``, figures as ``.png`` and ``.pdf``, all
flat in the output folder beside ``report.md``, and every file atomically. With Experiment 1
in the folder, ``readme_tables.md`` holds the README's results table (:mod:`.readme`).
Where experiment folders hold a sweep's ``timings.csv``, ``timings`` is the training time of
each experiment (:mod:`.timing`).
"""

from __future__ import annotations

import functools
import importlib.metadata
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

from matplotlib.figure import Figure

from d2cbrl.io import atomic_write_bytes
from d2cbrl.report import figures, readme, studies, tables, timing
from d2cbrl.report.conditions import Condition, ExperimentResults, load_results
from d2cbrl.report.tables import Table

__all__ = ["EXPERIMENTS", "MAX_CURVES", "ExperimentSpec", "build_report"]

FigureMaker = tuple[str, str, Callable[[], Figure]]  # (file stem, caption, draw)


def _no_tables(e: ExperimentResults, found: Sequence[ExperimentResults]) -> list[Table]:
    return []


class ExperimentSpec(NamedTuple):
    """How one of the paper's experiments is reported; ``related``: its tables that also read
    the other experiments found (every experiment of the results folder)."""

    title: str
    reproduces: str
    tables: Callable[[ExperimentResults], list[Table]]
    figures: Callable[[ExperimentResults], list[FigureMaker]]
    related: Callable[[ExperimentResults, Sequence[ExperimentResults]], list[Table]] = _no_tables


def _exp2_related(e: ExperimentResults, found: Sequence[ExperimentResults]) -> list[Table]:
    levels = tables.decay_levels_table(e, found)
    return [] if levels is None else [levels]


def _exp1(table: str, fig: str, coords: bool) -> ExperimentSpec:
    roman = {"table1": "I", "table2": "II"}[table]
    setting = "with global coordinates" if coords else "without global coordinates"
    experiment = "exp1-coords" if coords else "exp1-nocoords"

    def make_tables(e: ExperimentResults) -> list[Table]:
        return [
            tables.paper_table(
                e, table, f"Table {roman} — performance {setting} ({experiment}): ours vs. paper"
            ),
            tables.claims_table(
                e, table, f"Table {roman} — the paper's claims in the text vs. ours"
            ),
        ]

    def make_figures(e: ExperimentResults) -> list[FigureMaker]:
        c = e.conditions
        return [
            (
                f"{fig}a",
                f"Fig. {fig[-1]}a — average rewards {setting}",
                lambda: figures.curves_figure(
                    c,
                    "return",
                    title=f"Fig. {fig[-1]}a — Average rewards {setting}",
                    ylabel="Average reward per episode",
                ),
            ),
            (
                f"{fig}b",
                f"Fig. {fig[-1]}b — average steps {setting}",
                lambda: figures.curves_figure(
                    c,
                    "length",
                    title=f"Fig. {fig[-1]}b — Average steps {setting}",
                    ylabel="Average steps per episode",
                ),
            ),
        ]

    return ExperimentSpec(
        title=f"Experiment 1 — {setting}",
        reproduces=f"Table {roman} and Fig. {fig[-1]}",
        tables=make_tables,
        figures=make_figures,
    )


def _exp2_figures(e: ExperimentResults) -> list[FigureMaker]:
    return [
        (
            "fig5a",
            "Fig. 5a — average number of stored cases, per agent (left) and team (right)",
            lambda: figures.fig5a_figure(
                e.conditions, "Fig. 5a — Average number of stored cases, per agent and team"
            ),
        ),
        (
            "fig5b",
            "Fig. 5b — average rewards and success rate",
            lambda: figures.fig5b_figure(e, "Fig. 5b — Average rewards and success rate"),
        ),
    ]


def _exp3_figures(e: ExperimentResults) -> list[FigureMaker]:
    if not any(c.key.algo == "d2cbrl" for c in e.conditions):
        return []  # Fig. 6 is about D²CBRL-DQN alone
    return [
        (
            "fig6a",
            "Fig. 6a — average rewards: with experience sharing (left), without (right)",
            lambda: figures.heatmap_figure(e, "average_reward", "Fig. 6a — Average rewards"),
        ),
        (
            "fig6b",
            "Fig. 6b — average success rate: with experience sharing (left), without (right)",
            lambda: figures.heatmap_figure(e, "success_rate", "Fig. 6b — Average success rate"),
        ),
    ]


def _sharing_panels(e: ExperimentResults) -> dict[tuple[bool, int], list[Condition]]:
    """exp-sharing's conditions per (global coords, N), coords first."""
    panels: dict[tuple[bool, int], list[Condition]] = {}
    for c in e.conditions:
        panels.setdefault((c.key.global_coords, c.key.n_agents), []).append(c)
    return dict(sorted(panels.items(), key=lambda item: (not item[0][0], item[0][1])))


def _coords_text(coords: bool) -> str:
    return "with global coordinates" if coords else "without global coordinates"


def _sharing_tables(e: ExperimentResults) -> list[Table]:
    out = []
    for coords, style in ((True, "I"), (False, "II")):
        conditions = [c for c in e.conditions if c.key.global_coords == coords]
        if conditions:
            out.append(
                tables.conditions_table(
                    e,
                    f"exp_sharing_{'coords' if coords else 'nocoords'}",
                    f"Table {style} style — which sharing helps, {_coords_text(coords)}",
                    conditions,
                )
            )
    out.append(tables.study_improvement_table(e))
    return out


def _sharing_figures(e: ExperimentResults) -> list[FigureMaker]:
    makers: list[FigureMaker] = []
    for (coords, n), conditions in _sharing_panels(e).items():
        if len(conditions) > MAX_CURVES:
            continue
        stem = f"exp_sharing_{'coords' if coords else 'nocoords'}_n{n}"
        setting = f"{_coords_text(coords)}, N = {n}"
        for column, what, ylabel in (
            ("return", "average rewards", "Average reward per episode"),
            ("success", "success rate", "Success rate per episode"),
        ):
            makers.append(
                (
                    f"{stem}_{'reward' if column == 'return' else column}",
                    f"exp-sharing: {what}, {setting}",
                    functools.partial(
                        figures.curves_figure,
                        conditions,
                        column,
                        title=f"exp-sharing — {what.capitalize()}, {setting}",
                        ylabel=ylabel,
                    ),
                )
            )
    return makers


def _panels(e: ExperimentResults) -> dict[str, list[Condition]]:
    """A study of ``IMPROVEMENT_STUDIES``: its conditions per setting, in the report's order."""
    fields = tables.IMPROVEMENT_STUDIES[e.name]
    panels: dict[str, list[Condition]] = {}
    for c in e.conditions:
        panels.setdefault(tables.setting_of(c, fields), []).append(c)
    return panels


def _setting_panels(e: ExperimentResults) -> list[FigureMaker]:
    """Success and reward curves of a study of ``IMPROVEMENT_STUDIES``, a panel per setting."""
    panels = _panels(e)
    slug = _slug(e.name)
    return [
        (
            f"{slug}_{stem}",
            f"{e.name}: {what} per episode, a panel per setting",
            functools.partial(
                figures.panels_figure,
                panels,
                column,
                title=f"{e.name} — {what} per episode",
                ylabel=ylabel,
            ),
        )
        for stem, column, what, ylabel in (
            ("success", "success", "success rate", "Success rate"),
            ("reward", "return", "average reward", "Average reward"),
        )
    ]


def _with_improvement(title: str) -> ExperimentSpec:
    """A study's summary table and probability-of-improvement table, and its curves a panel
    per setting."""
    return ExperimentSpec(
        title=title,
        reproduces="",
        tables=lambda e: [
            tables.summary_table(e, f"{_slug(e.name)}_table"),
            tables.study_improvement_table(e),
        ],
        figures=_setting_panels,
    )


#: The paper's experiments by id (docs/design.md#experiments), and the studies beyond it with their
#: own section.
EXPERIMENTS: dict[str, ExperimentSpec] = {
    "exp1-coords": _exp1("table1", "fig3", coords=True),
    "exp1-nocoords": _exp1("table2", "fig4", coords=False),
    "exp2": ExperimentSpec(
        title="Experiment 2 — effect of the decay rule δ⁰",
        reproduces="Fig. 5",
        tables=lambda e: [tables.fig5_table(e), tables.fig5_claims(e)],
        figures=_exp2_figures,
        related=_exp2_related,
    ),
    "exp3": ExperimentSpec(
        title="Experiment 3 — case sharing over team sizes and grid sizes",
        reproduces="Fig. 6",
        tables=lambda e: [tables.fig6_table(e), tables.fig6_claims(e)],
        figures=_exp3_figures,
    ),
    "exp-comm": ExperimentSpec(
        title="Unreliable radios (issue 10)",
        reproduces="",
        tables=lambda e: [studies.comm_table(e, "exp_comm_table")],
        figures=lambda e: [
            (
                "exp_comm_faults",
                "exp-comm: success, reward, recovery after shift and KiB sent against each "
                "channel fault",
                lambda: studies.fault_figure(
                    e, "exp-comm — D²CBRL-DQN and shared replay under each channel fault"
                ),
            )
        ],
    ),
    "exp-memory": ExperimentSpec(
        title="Bounded memories (issue 10)",
        reproduces="",
        tables=lambda e: [studies.memory_table(e, "exp_memory_table")],
        figures=lambda e: [
            (
                "exp_memory_memory",
                "exp-memory: success and reward against the memory held",
                lambda: studies.memory_figure(e, "exp-memory — success and reward vs memory"),
            )
        ],
    ),
    "exp-sharing": ExperimentSpec(
        title="Which sharing helps — cases vs transitions vs parameters (beyond the paper)",
        reproduces="",
        tables=_sharing_tables,
        figures=_sharing_figures,
    ),
    "exp-scale": _with_improvement("Team size (issue 10)"),
    "exp-shifts": _with_improvement("Kinds of shift (issue 10)"),
}


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_").lower() or "runs"


#: More conditions than this make per-episode curves unreadable; other experiments then get
#: their table only.
MAX_CURVES = 8


def _generic(slug: str) -> ExperimentSpec:
    def make_figures(e: ExperimentResults) -> list[FigureMaker]:
        c = e.conditions
        if len(c) > MAX_CURVES:
            return []
        return [
            (
                f"{slug}_reward",
                f"{e.name}: average rewards",
                lambda: figures.curves_figure(
                    c, "return", title=f"{e.name} — Average rewards", ylabel="Average reward"
                ),
            ),
            (
                f"{slug}_steps",
                f"{e.name}: average steps",
                lambda: figures.curves_figure(
                    c, "length", title=f"{e.name} — Average steps", ylabel="Average steps"
                ),
            ),
        ]

    return ExperimentSpec(
        title="Other runs",
        reproduces="",
        tables=lambda e: [tables.summary_table(e, f"{slug}_table")],
        figures=make_figures,
    )


def _recovery_figure(e: ExperimentResults, slug: str) -> tuple[list[FigureMaker], str]:
    """The recovery-per-shift figure of an experiment (a panel per setting for the studies of
    ``IMPROVEMENT_STUDIES``), or why there is none."""
    if all(int(run.table["layout"].max()) == 0 for c in e.conditions for run in c.runs):
        return [], "no run has a shift"
    caption = f"Recovery after each shift ({e.name}; beyond the paper)"
    title = f"{e.name} — Recovery after each shift"
    if e.name in tables.IMPROVEMENT_STUDIES:
        panels = _panels(e)
        return [
            (f"{slug}_recovery", caption, lambda: figures.recovery_panels_figure(panels, title))
        ], ""
    if len(e.conditions) > MAX_CURVES:
        return [], f"{len(e.conditions)} conditions are more than {MAX_CURVES} lines can show"
    return [(f"{slug}_recovery", caption, lambda: figures.recovery_figure(e.conditions, title))], ""


def _setting(e: ExperimentResults) -> str:
    """The config fields that matter for comparing with the paper, over all conditions."""
    env = [c.config.env for c in e.conditions]
    parts = [
        ("grid G", {str(x.grid_size) for x in env}),
        ("agents N", {str(x.n_agents) for x in env}),
        ("obstacles", {str(x.n_obstacles) for x in env}),
        ("episodes", {str(c.config.episodes) for c in e.conditions}),
        ("shift every", {str(x.shift_every) for x in env}),
        ("max steps", {str(x.max_steps) for x in env}),
        ("global coords", {"yes" if x.global_coords else "no" for x in env}),
    ]
    return "; ".join(f"{name} {', '.join(sorted(v, key=_natural))}" for name, v in parts)


def _natural(text: str) -> tuple[int, float | str]:
    try:
        return (0, float(text))
    except ValueError:
        return (1, text)


def _profile_note(e: ExperimentResults) -> str:
    if e.profile == "paper":
        return "Profile `paper`: the paper's settings (DESIGN §4), so its numbers compare directly."
    if e.profile:
        return (
            f"Profile `{e.profile}`: fewer seeds and episodes and/or a smaller grid than the "
            "paper's, so compare with the paper's numbers in trend, not in value."
        )
    return "Profile unknown (no sweep.json); check the setting above against the paper's."


def _skipped_note(e: ExperimentResults) -> list[str]:
    lines = []
    if e.unfinished:
        shown = ", ".join(f"`{r}`" for r in e.unfinished[:5])
        more = f" and {len(e.unfinished) - 5} more" if len(e.unfinished) > 5 else ""
        lines.append(
            f"Skipped {len(e.unfinished)} unfinished run(s) (no summary.json): {shown}{more}."
        )
    for run, why in e.unreadable:
        lines.append(f"Skipped finished run `{run}`, unreadable: {why}")
    if e.not_started:
        lines.append(f"{e.not_started} run(s) listed in sweep.json have not started.")
    return lines


def _found_table(experiments: Sequence[ExperimentResults]) -> list[str]:
    lines = [
        "| Experiment | Reproduces | Profile | Conditions | Finished | Skipped (unfinished)"
        " | Unreadable | Not started | Seeds |",
        "|:---|:---|:---|---:|---:|---:|---:|---:|:---|",
    ]
    for e in experiments:
        spec = EXPERIMENTS.get(e.name)
        seeds = ", ".join(map(str, e.seeds)) or "—"
        lines.append(
            f"| `{e.name}` | {(spec.reproduces if spec else '') or '—'} | {e.profile or 'unknown'} "
            f"| {len(e.conditions)} | {e.n_finished} | {len(e.unfinished)} "
            f"| {len(e.unreadable)} | {e.not_started} | {seeds} |"
        )
    return lines


def _write_table(table: tables.Table, out: Path, written: list[Path], heading: str) -> list[str]:
    """Write ``table`` as Markdown, CSV and LaTeX into ``out`` (adding the paths to
    ``written``); return its section of ``report.md``."""
    for suffix, text in (
        ("md", tables.render_markdown(table)),
        ("csv", tables.render_csv(table)),
        ("tex", tables.render_latex(table)),
    ):
        path = out / f"{table.name}.{suffix}"
        atomic_write_bytes(path, text.encode("utf-8"))
        written.append(path)
    return [
        f"{heading} {table.title}",
        "",
        tables.render_markdown(table, title=False),
        f"Files: [{table.name}.md]({table.name}.md) · [CSV]({table.name}.csv) · "
        f"[LaTeX]({table.name}.tex)",
        "",
    ]


def _version() -> str:
    try:
        return importlib.metadata.version("d2cbrl")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def build_report(
    results_dir: str | Path,
    out_dir: str | Path,
    *,
    figures_too: bool = True,
    log: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write the tables and figures of every experiment in ``results_dir`` and an index
    ``report.md`` into ``out_dir``; return the paths written (``report.md`` last).

    Raises a ValueError when ``results_dir`` does not exist or holds no finished run, or when
    ``out_dir`` cannot be a folder. ``figures_too=False`` writes the tables only. ``log``
    receives a warning line per unreadable run (naming its folder, the file and why) and a
    line per experiment with unfinished runs.
    """
    experiments = load_results(results_dir)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"output folder {out} exists and is not a folder")
    written: list[Path] = []
    used: set[str] = set()
    made: dict[str, Table] = {}  # every table written, by name (the README's blocks reuse them)
    sections: list[str] = []
    for e in experiments:
        if log is not None:
            for run, why in e.unreadable:
                log(f"warning: skipped run {e.path / run}: {why}")
            if e.unfinished:
                log(f"{e.name}: skipped {len(e.unfinished)} unfinished run(s) (no summary.json)")
        if not e.conditions:
            sections += [f"## `{e.name}`", "", "No finished run yet.", *_skipped_note(e), ""]
            continue
        spec = EXPERIMENTS.get(e.name) if e.name not in used else None
        slug = _slug(e.name)
        while slug in used:
            slug += "_"
        used |= {slug, e.name}
        if spec is None:
            spec = _generic(slug)
        own = e.name in EXPERIMENTS and spec is EXPERIMENTS[e.name]
        heading = f"## {spec.title} (`{e.name}`)" if own else f"## `{e.name}`"
        sections += [heading, ""]
        if spec.reproduces:
            sections.append(f"Reproduces the paper's {spec.reproduces}.  ")
        sections += [f"Setting: {_setting(e)}.  ", _profile_note(e)]
        skipped = _skipped_note(e)
        if skipped:
            sections += ["", *[f"{line}  " for line in skipped[:-1]], skipped[-1]]
        sections.append("")
        adaptation = tables.adaptation_table(
            e, f"{slug}_adaptation", f"Adaptation after each shift ({e.name}; beyond the paper)"
        )
        stale = tables.stale_case_table(
            e,
            f"{slug}_stale_cases",
            f"Collisions on a case's action by episode after each shift ({e.name}; beyond the "
            "paper)",
        )
        own_tables = [*spec.tables(e), *spec.related(e, experiments)]
        for table in [*own_tables, adaptation, *([stale] if stale.rows else [])]:
            sections += _write_table(table, out, written, "###")
            made[table.name] = table
        if figures_too:
            makers = spec.figures(e)
            if not makers:
                why = (
                    f"{len(e.conditions)} conditions are more than {MAX_CURVES} curves can "
                    "show readably"
                    if len(e.conditions) > MAX_CURVES
                    else "no D²CBRL-DQN run"
                )
                sections += [f"No figures: {why}; see the table.", ""]
            recovery, why_not = _recovery_figure(e, slug)
            if why_not:
                sections += [f"No recovery-per-shift figure: {why_not}; see the table.", ""]
            for name, caption, make in [*makers, *recovery]:
                written += figures.write_figure(make, out, name)
                sections += [
                    f"### {caption}",
                    "",
                    f"![{caption}]({name}.png)",
                    "",
                    f"[{name}.png]({name}.png) · [PDF]({name}.pdf)",
                    "",
                ]
    if timing.has_timings(experiments):
        made["timings"] = timing.timing_table(experiments)
        sections += _write_table(made["timings"], out, written, "##")
    found = readme.blocks(experiments, made)
    if found:
        path = out / "readme_tables.md"
        atomic_write_bytes(path, readme.render(found).encode("utf-8"))
        written.append(path)
        sections += [
            "## The README's tables",
            "",
            "[readme_tables.md](readme_tables.md): "
            + ", ".join(f"`{key}`" for key in found)
            + ", as the README shows them between its `<!-- results:KEY:… -->` markers.",
            "",
        ]
    header = [
        "# d2cbrl report",
        "",
        f"Results folder: `{Path(results_dir)}` · built by `d2cbrl report` (d2cbrl {_version()}).",
        "Ours: mean ± sample std over seeds, and the interquartile mean (IQM) with a 95 % "
        "percentile-bootstrap CI; the paper's published numbers beside them.",
        "",
        *_found_table(experiments),
        "",
    ]
    report = out / "report.md"
    atomic_write_bytes(report, ("\n".join(header + sections).rstrip() + "\n").encode("utf-8"))
    written.append(report)
    return written
