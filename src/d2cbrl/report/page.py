"""An experiment's declared page (:class:`~d2cbrl.catalog.page.Page`) → its tables and figures.

The catalog says *what* a page shows, as data; this module makes each kind of entry from the
experiment's results: :func:`make_table` a table, :func:`make_figures` the figure makers
(drawn later, and only with figures on), :func:`recovery_figure` the recovery-per-shift figure
every experiment gets. An experiment the catalog does not hold, or that declares no page, gets
:func:`generic_page`: a summary table and reward and steps curves.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence

from matplotlib.figure import Figure

from d2cbrl.catalog import page_of
from d2cbrl.catalog.page import (
    MAX_CURVES,
    SUMMARY_METRICS,
    ClaimsTable,
    Curves,
    CurvesPerSetting,
    DecayLevelsTable,
    FaultFigure,
    Fig5aFigure,
    Fig5bFigure,
    Fig6Table,
    FigureEntry,
    HeatmapFigure,
    ImprovementTable,
    MemoryFigure,
    MetricsTable,
    Page,
    SettingPanels,
    TableEntry,
)
from d2cbrl.report import figures, paper_figures, studies
from d2cbrl.report.claims import claims_table
from d2cbrl.report.conditions import Condition, ExperimentResults, matches
from d2cbrl.report.metric_tables import metrics_table, paper_lookup, unconverged_note
from d2cbrl.report.paper_tables import decay_levels_table, fig6_table
from d2cbrl.report.study_tables import improvement_table, settings_of
from d2cbrl.report.table import Table

__all__ = [
    "FigureMaker",
    "generic_page",
    "improvement_entry",
    "make_figures",
    "make_table",
    "make_tables",
    "recovery_figure",
    "table",
]

FigureMaker = tuple[str, str, Callable[[], Figure]]  # (file stem, caption, draw)


def generic_page(name: str, slug: str) -> Page:
    """The section of an experiment without a declared page: every metric per condition, and
    reward and steps curves (up to :data:`~d2cbrl.catalog.page.MAX_CURVES` conditions)."""
    return Page(
        title="Other runs",
        tables=(MetricsTable(f"{slug}_table", f"Summary of `{name}`", SUMMARY_METRICS),),
        figures=(
            Curves(
                f"{slug}_reward",
                "return",
                caption=f"{name}: average rewards",
                title=f"{name} — Average rewards",
                ylabel="Average reward",
                max_conditions=MAX_CURVES,
            ),
            Curves(
                f"{slug}_steps",
                "length",
                caption=f"{name}: average steps",
                title=f"{name} — Average steps",
                ylabel="Average steps",
                max_conditions=MAX_CURVES,
            ),
        ),
    )


# -- tables ------------------------------------------------------------------------------------


def make_table(
    entry: TableEntry,
    experiment: ExperimentResults,
    found: Sequence[ExperimentResults] = (),
    settings: Sequence[str] = (),
) -> Table | None:
    """The table of one declared entry (None where the entry has nothing to show); ``found``:
    every experiment of the results folder (for the tables that compare with others),
    ``settings``: the page's (:attr:`~d2cbrl.catalog.page.Page.settings`)."""
    if isinstance(entry, MetricsTable):
        conditions = [c for c in experiment.conditions if matches(c, entry.where)]
        if not conditions:
            return None
        notes = entry.notes
        if entry.unconverged_note:
            notes = (*notes, unconverged_note(conditions))
        return metrics_table(
            entry.name,
            entry.title,
            conditions,
            entry.metrics,
            first_column=entry.first_column,
            paper_values=None if entry.paper is None else paper_lookup(entry.paper),
            notes=notes,
        )
    if isinstance(entry, ClaimsTable):
        return claims_table(entry, experiment.conditions)
    if isinstance(entry, Fig6Table):
        return fig6_table(entry, experiment)
    if isinstance(entry, DecayLevelsTable):
        return decay_levels_table(entry, experiment, found)
    if isinstance(entry, ImprovementTable):
        return improvement_table(
            experiment,
            entry.name,
            entry.title,
            within=settings,
            where=entry.where,
            overall_only=entry.overall_only,
        )
    raise TypeError(f"no table is made from a {type(entry).__name__}")


def make_tables(
    page: Page, experiment: ExperimentResults, found: Sequence[ExperimentResults] = ()
) -> list[Table]:
    """The page's tables, in its order (those with nothing to show left out)."""
    made = (make_table(entry, experiment, found, page.settings) for entry in page.tables)
    return [t for t in made if t is not None]


def table(
    experiment: ExperimentResults, name: str, found: Sequence[ExperimentResults] = ()
) -> Table | None:
    """The table called ``name`` of the experiment's declared page (None where it has
    nothing to show); ValueError when the experiment declares no page or no such table."""
    page = page_of(experiment.name)
    if page is None:
        raise ValueError(f"experiment {experiment.name!r} declares no report page")
    return make_table(page.table(name), experiment, found, page.settings)


def improvement_entry(page: Page) -> ImprovementTable | None:
    """The page's probability-of-improvement table over all its conditions, if it declares
    one."""
    return next((t for t in page.tables if isinstance(t, ImprovementTable) and not t.where), None)


# -- figures -----------------------------------------------------------------------------------


def _coords_text(coords: bool) -> str:
    return "with global coordinates" if coords else "without global coordinates"


def _curves_per_setting(
    entry: CurvesPerSetting, experiment: ExperimentResults
) -> list[FigureMaker]:
    """Success and reward curves per (coordinates, N) setting, coordinates first."""
    panels: dict[tuple[bool, int], list[Condition]] = {}
    for c in experiment.conditions:
        panels.setdefault((c.value("env.global_coords"), c.value("env.n_agents")), []).append(c)
    makers: list[FigureMaker] = []
    for (coords, n), conditions in sorted(panels.items(), key=lambda p: (not p[0][0], p[0][1])):
        if len(conditions) > entry.max_conditions:
            continue
        stem = f"{entry.stem}_{'coords' if coords else 'nocoords'}_n{n}"
        setting = f"{_coords_text(coords)}, N = {n}"
        for column, what, ylabel in (
            ("return", "average rewards", "Average reward per episode"),
            ("success", "success rate", "Success rate per episode"),
        ):
            makers.append(
                (
                    f"{stem}_{'reward' if column == 'return' else column}",
                    f"{entry.experiment}: {what}, {setting}",
                    functools.partial(
                        figures.curves_figure,
                        conditions,
                        column,
                        title=f"{entry.experiment} — {what.capitalize()}, {setting}",
                        ylabel=ylabel,
                    ),
                )
            )
    return makers


def _figure(entry: FigureEntry, page: Page, experiment: ExperimentResults) -> list[FigureMaker]:
    """The figure makers of one declared entry (none where it has nothing to draw)."""
    conditions = experiment.conditions
    draw: Callable[[], Figure]
    if isinstance(entry, CurvesPerSetting):
        return _curves_per_setting(entry, experiment)
    if isinstance(entry, Curves):
        if entry.max_conditions is not None and len(conditions) > entry.max_conditions:
            return []
        draw = functools.partial(
            figures.curves_figure, conditions, entry.column, title=entry.title, ylabel=entry.ylabel
        )
    elif isinstance(entry, SettingPanels):
        draw = functools.partial(
            figures.panels_figure,
            settings_of(conditions, page.settings),
            entry.column,
            title=entry.title,
            ylabel=entry.ylabel,
        )
    elif isinstance(entry, Fig5aFigure):
        draw = functools.partial(paper_figures.fig5a_figure, conditions, entry.title, entry.paper)
    elif isinstance(entry, Fig5bFigure):
        draw = functools.partial(paper_figures.fig5b_figure, experiment, entry.title)
    elif isinstance(entry, HeatmapFigure):
        if not any(c.algo == "d2cbrl" for c in conditions):
            return []  # Fig. 6 is about D²CBRL-DQN alone
        draw = functools.partial(
            paper_figures.heatmap_figure, experiment, entry.metric, entry.title
        )
    elif isinstance(entry, FaultFigure):
        draw = functools.partial(studies.fault_figure, experiment, entry.title)
    elif isinstance(entry, MemoryFigure):
        draw = functools.partial(studies.memory_figure, experiment, entry.title)
    else:
        raise TypeError(f"no figure is drawn from a {type(entry).__name__}")
    return [(entry.name, entry.caption, draw)]


def make_figures(page: Page, experiment: ExperimentResults) -> list[FigureMaker]:
    """The page's figure makers, in its order."""
    return [maker for entry in page.figures for maker in _figure(entry, page, experiment)]


def recovery_figure(
    page: Page, experiment: ExperimentResults, slug: str
) -> tuple[list[FigureMaker], str]:
    """The recovery-per-shift figure of an experiment (a panel per setting where the page
    declares settings), or why there is none."""
    e = experiment
    if all(int(run.table["layout"].max()) == 0 for c in e.conditions for run in c.runs):
        return [], "no run has a shift"
    caption = f"Recovery after each shift ({e.name}; beyond the paper)"
    title = f"{e.name} — Recovery after each shift"
    if page.settings:
        panels = settings_of(e.conditions, page.settings)
        draw = functools.partial(figures.recovery_panels_figure, panels, title)
        return [(f"{slug}_recovery", caption, draw)], ""
    if len(e.conditions) > MAX_CURVES:
        return [], f"{len(e.conditions)} conditions are more than {MAX_CURVES} lines can show"
    draw = functools.partial(figures.recovery_figure, e.conditions, title)
    return [(f"{slug}_recovery", caption, draw)], ""
