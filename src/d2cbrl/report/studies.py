"""The figures of two studies beyond the paper: ``exp-comm`` and ``exp-memory``.

``exp-comm``: D²CBRL-DQN (cases) and shared replay (transitions) under each channel fault
alone. :func:`comm_fault` reads a condition's fault from its config (never from a sweep label,
so hand-made folders report too); :func:`fault_figure` plots success, reward and recovery
against each fault's level, one line per sharing learner, with the learners without sharing
(D²CBRL-DQN's own case bases, IDQN) and DQN_Sh(CBR) as horizontal reference lines, and
its table (declared in :mod:`d2cbrl.catalog.studies`) adds the bytes broadcast per episode
(an upper bound, ``sent_kib_bound`` of :mod:`.measures`).

``exp-memory``: :func:`memory_figure` plots success and reward against the memory held —
per agent, in KiB (cases × :func:`d2cbrl.cbr.case_bytes`) — one line per learner through its
caps K; its table gives cases and bytes beside success and reward.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from d2cbrl.config import CBRConfig, ChannelConfig
from d2cbrl.report import figures
from d2cbrl.report.conditions import Condition, ExperimentResults, algo_label

__all__ = [
    "FAULTS",
    "comm_fault",
    "fault_figure",
    "memory_figure",
]

#: The channel's faults, in the order of the figure's columns: field → axis label.
FAULTS: dict[str, str] = {
    "drop_prob": "drop probability",
    "delay": "delay (steps)",
    "range_limit": "range limit (cells)",
    "case_budget": "case budget (cases / message)",
}
_PANELS = (("success_rate", "Success rate (%)"), ("average_reward", "Average reward"))
_RECOVERY = ("recovery_after_shift", "Recovery (episodes)")
_SENT = ("sent_kib_bound", "Sent KiB / episode (≤)")


class _Point(NamedTuple):
    mean: float
    std: float


def _over_seeds(condition: Condition, metric_id: str) -> _Point | None:
    """Mean ± sample std over seeds of one metric (no bootstrap: the figures show no IQM)."""
    values = condition.values(metric_id)
    if not values:
        return None
    std = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
    return _Point(float(np.mean(values)), std)


#: The learners whose sharing the channel's faults degrade, one line each in the figure.
FAULTED = ("d2cbrl", "shared_replay")


def comm_fault(condition: Condition) -> tuple[str, Any] | None:
    """``(fault, level)`` of a D²CBRL-DQN or shared-replay condition with sharing whose
    channel differs from the perfect one in at most one fault (``("perfect", None)`` when in
    none); None for anything else (references, or several faults at once)."""
    config = condition.config
    if config.algo not in FAULTED or not config.sharing:
        return None
    perfect = ChannelConfig()
    differ = [f for f in FAULTS if getattr(config.channel, f) != getattr(perfect, f)]
    if not differ:
        return ("perfect", None)
    if len(differ) > 1:
        return None
    return (differ[0], getattr(config.channel, differ[0]))


def _references(experiment: ExperimentResults) -> list[Condition]:
    """D²CBRL-DQN without sharing, IDQN (shared replay without it), then DQN_Sh(CBR): the
    reference lines."""
    no_sharing = [c for c in experiment.conditions if c.algo == "d2cbrl" and not c.sharing]
    independent = [c for c in experiment.conditions if c.algo == "idqn"]
    central = [c for c in experiment.conditions if c.algo == "dqn_sh_cbr"]
    return no_sharing + independent + central


def _level_text(fault: str, level: Any) -> str:
    if level is None:
        return "0" if fault in ("drop_prob", "delay") else "∞"
    return f"{level:g}"


def _sweep(experiment: ExperimentResults, fault: str, algo: str) -> list[tuple[str, Condition]]:
    """(level text, condition) of ``algo`` along one fault: the perfect channel first, then
    by level."""
    points = []
    for condition in experiment.conditions:
        found = comm_fault(condition)
        if found is not None and condition.algo == algo and found[0] in ("perfect", fault):
            points.append((found[1], condition))
    points.sort(key=lambda p: (p[0] is not None, p[0] if p[0] is not None else 0))
    if fault in ("range_limit", "case_budget"):  # unlimited is the loosest: last
        points = points[1:] + points[:1] if points and points[0][0] is None else points
    return [(_level_text(fault, level), c) for level, c in points]


def _levels(experiment: ExperimentResults, fault: str) -> list[str]:
    """The level texts along one fault over every faulted learner, in the sweep's order."""
    levels: list[str] = []
    for algo in FAULTED:
        for text, _ in _sweep(experiment, fault, algo):
            if text not in levels:
                levels.append(text)
    return levels


def fault_figure(experiment: ExperimentResults, title: str) -> Figure:
    """Success, reward, recovery after shift and KiB sent per episode (rows) against each
    fault's level (columns):
    each sharing learner's mean ± 1 std over seeds, the references as horizontal lines. The
    x axis holds the levels of every learner (a learner without a run at a level skips it)."""
    rows = (*_PANELS, _RECOVERY, _SENT)
    fig = Figure(figsize=(12, 10.5), layout="constrained")
    axes = fig.subplots(len(rows), len(FAULTS), squeeze=False, sharey="row")
    references = _references(experiment)
    for column, (fault, xlabel) in enumerate(FAULTS.items()):
        lines = {algo: dict(_sweep(experiment, fault, algo)) for algo in FAULTED}
        levels = _levels(experiment, fault)
        for row, (metric_id, ylabel) in enumerate(rows):
            ax = axes[row][column]
            for algo, points in lines.items():
                aggs = [(i, _over_seeds(points[t], metric_id)) for i, t in enumerate(levels)
                        if t in points]  # fmt: skip
                shown = [(i, a) for i, a in aggs if a is not None]
                if shown:
                    x = np.array([i for i, _ in shown])
                    mean = np.array([a.mean for _, a in shown])
                    std = np.array([a.std for _, a in shown])
                    colour = figures.ALGO_COLOURS[(algo, True)]
                    ax.errorbar(x, mean, yerr=std, color=colour, marker="o", ms=4, capsize=3,
                                label=algo_label(algo))  # fmt: skip
            for reference in references:
                agg = _over_seeds(reference, metric_id)
                if agg is not None:
                    colour = figures.ALGO_COLOURS.get(
                        (reference.algo, reference.sharing), figures.OTHER_COLOUR
                    )
                    ax.axhline(agg.mean, color=colour, ls="--", lw=1.2, label=reference.label)
            ax.set_xticks(range(len(levels)), levels)
            if row == len(rows) - 1:
                ax.set_xlabel(xlabel)
            if column == 0:
                ax.set_ylabel(ylabel)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=max(1, len(labels)))
    fig.suptitle(title, fontsize=12, fontweight="bold")
    return fig


class _MemoryLine(NamedTuple):
    """A line of the memory figure: one learner's conditions along one way to bound memory."""

    label: str
    dashed: bool
    conditions: list[Condition]
    point_label: Callable[[Condition], str]  # the point's text ("K=20", "δ⁰=0.3")


def _cap_text(condition: Condition) -> str:
    k = condition.config.cbr.max_cases
    return "K=∞" if k is None else f"K={k}"


def _decay_text(condition: Condition) -> str:
    return f"δ⁰={condition.config.cbr.delta_zero:g}"


def _memory_lines(experiment: ExperimentResults) -> list[_MemoryLine]:
    """Per case-based learner: its caps K at the default δ⁰ (largest memory first), then, where
    the study has them, its decay rules δ⁰ with unbounded memory (Experiment 2's way to bound a
    memory; smallest δ⁰ first) — the unbounded default run is a point of both."""
    default = CBRConfig().delta_zero
    caps: dict[str, list[Condition]] = {}
    decay: dict[str, list[Condition]] = {}
    for condition in experiment.conditions:
        if condition.algo not in ("dqn_sh_cbr", "d2cbrl"):
            continue
        name = algo_label(condition.algo, condition.sharing)
        if condition.config.cbr.delta_zero == default:
            caps.setdefault(name, []).append(condition)
        if condition.config.cbr.max_cases is None:
            decay.setdefault(name, []).append(condition)
    lines = []
    for name, group in caps.items():
        group.sort(key=lambda c: -(c.config.cbr.max_cases or np.inf))
        lines.append(_MemoryLine(name, False, group, _cap_text))
    for name, group in decay.items():
        if len(group) > 1:  # more than the unbounded default run
            group.sort(key=lambda c: c.config.cbr.delta_zero)
            lines.append(_MemoryLine(f"{name}, decay δ⁰", True, group, _decay_text))
    return lines


def memory_figure(experiment: ExperimentResults, title: str) -> Figure:
    """Success and reward (panels) against the memory each agent holds (mean KiB over the
    run): per learner a solid line through its caps K, each point labelled with K, and a
    dashed one through its decay rules δ⁰ where the study has them."""
    fig = Figure(figsize=(10, 4.4), layout="constrained")
    axes = fig.subplots(1, len(_PANELS), squeeze=False)[0]
    for ax, (metric_id, ylabel) in zip(axes, _PANELS, strict=True):
        for line in _memory_lines(experiment):
            points = []
            for condition in line.conditions:
                memory = _over_seeds(condition, "stored_kib")
                value = _over_seeds(condition, metric_id)
                if memory is not None and value is not None:
                    points.append((memory.mean, value.mean, value.std, condition))
            if not points:
                continue
            first = line.conditions[0]
            colour = figures.ALGO_COLOURS.get((first.algo, first.sharing), figures.OTHER_COLOUR)
            x, y, err = (np.array([p[i] for p in points]) for i in range(3))
            style = {"marker": "s", "linestyle": "--"} if line.dashed else {"marker": "o"}
            ax.errorbar(x, y, yerr=err, color=colour, ms=4, capsize=3, label=line.label, **style)
            offset = (3, -9) if line.dashed else (3, 3)
            for xi, yi, _, condition in points:
                ax.annotate(line.point_label(condition), (xi, yi), fontsize=7, xytext=offset,
                            textcoords="offset points")  # fmt: skip
        xs = [x for line in ax.get_lines() for x in line.get_xdata() if x > 0]
        if xs and max(xs) > 5 * min(xs):  # the caps' few KiB beside no decay's tens: log x
            ax.set_xscale("log")
            ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("Stored per agent (KiB, mean over episodes)")
        ax.set_ylabel(ylabel)
    handles, labels = axes[0].get_legend_handles_labels()
    if labels:
        fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 4))
    fig.suptitle(title, fontsize=12, fontweight="bold")
    return fig
