"""An experiment's report page, declared as data beside its grid (:class:`~.grid.Experiment`).

A :class:`Page` lists the tables and figures ``d2cbrl report`` makes for the experiment, the
claims it tests (:class:`ClaimSpec`) and the paper's numbers it shows beside ours
(:class:`PaperCell`). The entries name *what* to show; :mod:`d2cbrl.report.page` knows how to
make each kind from a results folder. The catalog imports nothing but the config, so the sweep
(``d2cbrl.experiments``) and the report (``d2cbrl.report``, which reads result files only)
read the same declaration.

Conditions are picked by a :data:`Match`: dotted config fields (``"algo"``, ``"sharing"``,
``"env.n_agents"``, ``"cbr.delta_zero"``) and the value a condition must hold (floats
compared with :func:`math.isclose`). A *setting* (:attr:`Page.settings`) and a *cell*
(:attr:`ClaimSpec.cells`) are the values of some of the fields the experiment's axes set.

Every experiment also gets, without declaring them, its adaptation table, its stale-case table
and its recovery-per-shift figure (a panel per setting where :attr:`Page.settings` is set).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, TypeAlias

from d2cbrl.catalog.paper import PaperValue

__all__ = [
    "ALGO_LABELS",
    "CELL_STATISTICS",
    "CLAIM_STATISTICS",
    "MAX_CURVES",
    "MIN_FOR_VERDICT",
    "SUMMARY_METRICS",
    "TABLE_METRICS",
    "ClaimSpec",
    "ClaimsTable",
    "Curves",
    "CurvesPerSetting",
    "DecayLevelsTable",
    "FaultFigure",
    "Fig5aFigure",
    "Fig5bFigure",
    "Fig6Table",
    "FigureEntry",
    "HeatmapFigure",
    "ImprovementTable",
    "Match",
    "MemoryFigure",
    "MetricsTable",
    "Page",
    "PaperCell",
    "SettingPanels",
    "TableEntry",
    "learner",
]

#: Dotted config field → the value a condition must hold.
Match: TypeAlias = Mapping[str, Any]

#: Display names of the learners, as the paper writes them (and of the two sharing baselines
#: beyond the paper, docs/design.md#other-sharing-learners).
ALGO_LABELS: dict[str, str] = {
    "idqn": "IDQN",
    "dqn_sh_cbr": "DQN_Sh(CBR)",
    "d2cbrl": "D²CBRL-DQN",
    "shared_replay": "Shared replay",
    "param_sharing": "Parameter sharing",
}

#: The metrics of Tables I / II (metric ids of :data:`d2cbrl.report.measures.METRICS`).
TABLE_METRICS: tuple[str, ...] = (
    "average_reward",
    "average_steps_to_convergence",
    "average_episode_length",
    "success_rate",
    "recovery_after_shift",
)
#: Table I / II's metrics and the stored cases: the summary of any experiment.
SUMMARY_METRICS: tuple[str, ...] = (*TABLE_METRICS, "stored_cases", "stored_cases_team")

#: More conditions than this make per-episode curves unreadable.
MAX_CURVES = 8

#: The evidence a claim's verdict needs: paired seeds (with two, a percentile bootstrap CI is
#: the seeds' range, far too confident for a 95 % statement) or cells (and, for a trend,
#: values of the field it runs along).
MIN_FOR_VERDICT = 3


def learner(algo: str, *, sharing: bool = True, where: Match | None = None) -> dict[str, Any]:
    """The match of one learner (with its sharing unless ``sharing=False``), and ``where``'s
    fields: ``learner("d2cbrl", where={"cbr.delta_zero": 0.0})``."""
    return {"algo": algo, "sharing": sharing, **(where or {})}


@dataclass(frozen=True)
class PaperCell:
    """A published number shown beside ours: the condition and metric it belongs to, and
    ``mark`` after it (``" †"``: a footnote of the table)."""

    match: Match
    metric: str
    value: PaperValue
    mark: str = ""


# -- claims ------------------------------------------------------------------------------------

#: Statistics of a claim over the seeds two conditions share (paired: the same layouts):
#: ``reduction`` 100 · (baseline − ours) / baseline, ``difference`` ours − baseline,
#: ``ratio`` baseline / ours, ``value`` ours alone.
CLAIM_STATISTICS = ("reduction", "difference", "ratio", "value")
#: Statistics of a claim across cells (one gain of ours over the baseline per cell): ``mean``
#: (bootstrap CI over cells), ``positive`` (cells with a positive gain; sign test) and
#: ``spearman_rho`` (the gains' rank trend along :attr:`ClaimSpec.along`).
CELL_STATISTICS = ("mean", "positive", "spearman_rho")


@dataclass(frozen=True)
class ClaimSpec:
    """One claim to test on our runs; :func:`d2cbrl.report.claims.evaluate` makes its row.

    ``ours`` and ``baseline`` pick the conditions compared (``baseline`` None: a value claim).
    ``paper_text`` is the number as the paper prints it, or its words where it prints none;
    ``paper_derived`` the same quantity recomputed from the paper's own tables. ``direction``:
    the claimed sign of the effect where the paper gives words only (+1 larger, −1 smaller).
    A claim across cells names the fields that make a cell (``cells``), compares ``ours`` with
    ``baseline`` within each, and for ``spearman_rho`` the field the gain should grow with
    (``along``) and its name in the text (``along_name``). ``bootstrap_key`` seeds the
    claim's bootstrap (default: its text and metric), so that a CI does not change with the
    wording of another claim.
    """

    text: str
    metric: str
    statistic: str
    unit: str  # "%", "pp", "×", "reward", "episodes", "steps"; across cells also "cells", "rho"
    ours: Match
    baseline: Match | None = None
    paper_text: float | str | None = None
    paper_derived: float | None = None
    direction: float = 1.0
    cells: tuple[str, ...] = ()
    along: str = ""
    along_name: str = ""
    bootstrap_key: str | None = None

    def __post_init__(self) -> None:
        allowed = CELL_STATISTICS if self.cells else CLAIM_STATISTICS
        if self.statistic not in allowed:
            raise ValueError(
                f"ClaimSpec {self.text!r}: statistic must be one of {allowed}, "
                f"got {self.statistic!r}"
            )
        if (self.baseline is None) != (self.statistic == "value"):
            raise ValueError(f"ClaimSpec {self.text!r}: baseline is None exactly for 'value'")
        if (self.statistic == "spearman_rho") != bool(self.along):
            raise ValueError(f"ClaimSpec {self.text!r}: along is set exactly for 'spearman_rho'")

    @property
    def across_cells(self) -> bool:
        """True for a claim tested across cells rather than over seeds."""
        return bool(self.cells)


# -- tables ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MetricsTable:
    """Rows grouped by metric, one per condition: mean ± std and IQM [95 % CI] over seeds,
    and a "Paper" column where ``paper`` is given (its cells where they match). ``where``:
    only the conditions that match it (no table when none does). ``unconverged_note``: a note
    counting the (agent, layout) pairs that never converged."""

    name: str
    title: str
    metrics: tuple[str, ...]
    first_column: str = "Condition"
    where: Match = field(default_factory=dict)
    paper: tuple[PaperCell, ...] | None = None
    notes: tuple[str, ...] = ()
    unconverged_note: bool = False


@dataclass(frozen=True)
class ClaimsTable:
    """The claims and our verdicts, all over seeds or all across cells. ``paper_header``
    heads the column of the paper's words or numbers; ``derived_header`` that of
    :attr:`ClaimSpec.paper_derived` (claims over seeds); ``notes`` follow the table's own."""

    name: str
    title: str
    claims: tuple[ClaimSpec, ...]
    paper_header: str = "Paper (text)"
    derived_header: str = ""
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if len({claim.across_cells for claim in self.claims}) > 1:
            raise ValueError(
                f"ClaimsTable {self.name!r}: its claims must be all over seeds or all across cells"
            )


@dataclass(frozen=True)
class Fig6Table:
    """Fig. 6 as numbers: reward and success per (N, G) cell of D²CBRL-DQN, with and without
    sharing."""

    name: str
    title: str


@dataclass(frozen=True)
class DecayLevelsTable:
    """This experiment's δ⁰ levels beside the conditions of other experiments in the same
    results folder whose configs differ from one of this one's only in ``cbr.delta_zero``
    (no table when there is none)."""

    name: str
    title: str
    metrics: tuple[str, ...]
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class ImprovementTable:
    """The probability of improvement of D²CBRL-DQN over each other learner of the same
    setting (:attr:`Page.settings`), and over all settings. ``where``: only the conditions
    that match it; ``overall_only``: only the rows over all settings."""

    name: str
    title: str
    where: Match = field(default_factory=dict)
    overall_only: bool = False


TableEntry: TypeAlias = MetricsTable | ClaimsTable | Fig6Table | DecayLevelsTable | ImprovementTable


# -- figures -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Curves:
    """Per-episode curves of an ``episodes.csv`` column, one per condition; none drawn when
    there are more than ``max_conditions`` conditions."""

    name: str
    column: str
    caption: str
    title: str
    ylabel: str
    max_conditions: int | None = None


@dataclass(frozen=True)
class SettingPanels:
    """Per-episode curves of a column, a panel per setting (:attr:`Page.settings`)."""

    name: str
    column: str
    caption: str
    title: str
    ylabel: str


@dataclass(frozen=True)
class CurvesPerSetting:
    """Success and reward curves, one figure per (coordinates, N) setting, named
    ``<stem>_<coords|nocoords>_n<N>_<reward|success>``; a setting with more than
    ``max_conditions`` conditions gets none."""

    stem: str
    experiment: str  # as the captions and titles name it
    max_conditions: int


@dataclass(frozen=True)
class Fig5aFigure:
    """Fig. 5a: stored cases per agent and per team over episodes, with the paper's stored-case
    averages (``paper``: δ⁰ → cases) in a corner."""

    name: str
    caption: str
    title: str
    paper: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class Fig5bFigure:
    """Fig. 5b: reward and success per algorithm × δ⁰ as grouped bars."""

    name: str
    caption: str
    title: str


@dataclass(frozen=True)
class HeatmapFigure:
    """Fig. 6: a metric of D²CBRL-DQN per N × G, with and without sharing (none without a
    D²CBRL-DQN run)."""

    name: str
    metric: str
    caption: str
    title: str


@dataclass(frozen=True)
class FaultFigure:
    """exp-comm: success, reward, recovery and KiB sent against each channel fault."""

    name: str
    caption: str
    title: str


@dataclass(frozen=True)
class MemoryFigure:
    """exp-memory: success and reward against the memory held."""

    name: str
    caption: str
    title: str


FigureEntry: TypeAlias = (
    Curves
    | SettingPanels
    | CurvesPerSetting
    | Fig5aFigure
    | Fig5bFigure
    | HeatmapFigure
    | FaultFigure
    | MemoryFigure
)


# -- the page ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Page:
    """An experiment's section of the report.

    ``title`` heads the section; ``reproduces`` names the paper's artefacts in words ("Table I
    and Fig. 3"; empty beyond the paper) and ``artefacts`` by file stem, as ``sweep.json``
    records them. ``settings``: the config fields that make a setting (the probability of
    improvement compares within one; the panel figures draw one each). ``readme_metrics``: the
    columns a study's README table adds to the common ones (None: no README table);
    ``readme_tables``: declared tables that ``readme_tables.md`` also holds as blocks (the
    table's name with ``-`` for ``_``, then the profile: ``exp-pogema-poi-per-agent-quick``).
    """

    title: str
    reproduces: str = ""
    artefacts: tuple[str, ...] = ()
    settings: tuple[str, ...] = ()
    tables: tuple[TableEntry, ...] = ()
    figures: tuple[FigureEntry, ...] = ()
    readme_metrics: tuple[str, ...] | None = None
    readme_tables: tuple[str, ...] = ()

    def table(self, name: str) -> TableEntry:
        """The declared table called ``name``; ValueError naming the declared ones otherwise."""
        for entry in self.tables:
            if entry.name == name:
                return entry
        names = ", ".join(t.name for t in self.tables)
        raise ValueError(f"no table {name!r} on the page {self.title!r}; it has: {names}")
