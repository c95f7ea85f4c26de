"""The paper's Figs. 5a, 5b and 6, drawn from result files (the line figures: :mod:`.figures`).

Fig. 5a: stored cases per agent and per team over episodes (per-episode curves, as Figs. 3–4).
Fig. 5b: reward and success per algorithm × δ⁰ as grouped bars, ± std, the seeds as dots.
Fig. 6: a metric of D²CBRL-DQN per N × G as two heatmaps, with and without sharing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from d2cbrl.report.conditions import Condition, ExperimentResults, algo_label
from d2cbrl.report.figures import (
    ALGO_COLOURS,
    NOTE_COLOUR,
    OTHER_COLOUR,
    FloatArray,
    corner_note,
    curves_subtitle,
    draw_curves,
    legend,
    smoothing_window,
)
from d2cbrl.report.measures import METRICS
from d2cbrl.report.stats import aggregate

__all__ = ["fig5a_figure", "fig5a_note", "fig5b_figure", "heatmap_figure"]


def fig5a_figure(
    conditions: Sequence[Condition], title: str, paper: Sequence[tuple[float, float]] = ()
) -> Figure:
    """Fig. 5a: stored cases per agent (left) and for the whole team (right) over episodes;
    ``paper``: the paper's (δ⁰, stored cases) of D²CBRL-DQN, noted in a corner."""
    window = smoothing_window(min(c.config.env.shift_every for c in conditions))
    fig = Figure(figsize=(11.0, 4.6), layout="constrained")
    left, right = fig.subplots(1, 2)
    draw_curves(left, conditions, "case_base_size", window, labelled=True)
    drawn = draw_curves(right, conditions, "team_case_base_size", window, labelled=False)
    left.set_title("per agent (the case base it uses)", fontsize=10)
    right.set_title("team (all cases the team holds)", fontsize=10)
    left.set_ylabel("Stored cases")
    if not drawn:
        right.text(
            0.5,
            0.5,
            "— no team counts: these runs' files predate team_case_base_size",
            transform=right.transAxes,
            ha="center",
            va="center",
            fontsize=9,
            color=NOTE_COLOUR,
        )
    fig.suptitle(title, fontsize=12, fontweight="bold")
    fig.supxlabel(curves_subtitle(conditions, window), fontsize=8.5, color=NOTE_COLOUR)
    legend(fig, left, conditions)
    if paper:
        corner_note(left, fig5a_note(paper))
    return fig


def fig5a_note(paper: Sequence[tuple[float, float]]) -> str:
    """The paper's stored-case averages (δ⁰, cases), for a corner of Fig. 5a."""
    levels = "   ".join(f"δ⁰ = {delta_zero:g}: {cases:g}" for delta_zero, cases in paper)
    return f"Paper, D²CBRL-DQN, mean over the run:\n{levels}"


# ---------------------------------------------------------------------------------------------
# Fig. 5b: grouped bars
# ---------------------------------------------------------------------------------------------


def _bar_panel(ax: Axes, experiment: ExperimentResults, metric_id: str) -> list[float]:
    """Bars per algorithm (groups) × δ⁰ (bars), ± std, with the seeds as dots; the δ⁰ values."""
    metric = METRICS[metric_id]
    algos = list(dict.fromkeys((c.algo, c.sharing) for c in experiment.conditions))
    deltas = sorted({c.value("cbr.delta_zero") for c in experiment.conditions})
    width = 0.8 / len(deltas)
    for g, (algo, sharing) in enumerate(algos):
        colour = ALGO_COLOURS.get((algo, sharing), OTHER_COLOUR)
        for b, delta_zero in enumerate(deltas):
            found = [
                c
                for c in experiment.conditions
                if (c.algo, c.sharing) == (algo, sharing)
                and math.isclose(c.value("cbr.delta_zero"), delta_zero)
            ]
            agg = aggregate(found[0], metric_id) if found else None
            if agg is None:
                continue
            x = g - 0.4 + width * (b + 0.5)
            decays = delta_zero > 0
            ax.bar(
                x,
                agg.mean,
                width * 0.9,
                color=colour if decays else "white",
                edgecolor=colour,
                hatch=None if decays else "////",
                lw=1.4,
                zorder=2,
            )
            ax.errorbar(x, agg.mean, yerr=agg.std, color="#222222", capsize=4, lw=1.1, zorder=3)
            values = list(found[0].values(metric_id))
            offsets = np.linspace(-0.22, 0.22, len(values)) * width if len(values) > 1 else [0.0]
            ax.scatter(
                x + np.asarray(offsets),
                values,
                s=9,
                color="#222222",
                alpha=0.55,
                lw=0,
                zorder=4,
            )
    ax.set_xticks(range(len(algos)), [algo_label(a, s) for a, s in algos])
    ax.set_xlim(-0.6, len(algos) - 0.4)
    ax.axhline(0.0, color="#444444", lw=0.8, zorder=1)
    ax.grid(axis="x", visible=False)
    ax.set_ylabel(metric.label)
    return deltas


def fig5b_figure(experiment: ExperimentResults, title: str) -> Figure:
    """Fig. 5b: average reward (left) and success rate (right) per algorithm × δ⁰."""
    fig = Figure(figsize=(9.0, 4.2), layout="constrained")
    left, right = fig.subplots(1, 2)
    deltas = _bar_panel(left, experiment, "average_reward")
    _bar_panel(right, experiment, "success_rate")
    right.set_ylim(0, 105)
    left.set_title("Average reward", fontsize=10)
    right.set_title("Success rate", fontsize=10)
    handles = [
        Patch(
            facecolor="#777777" if d > 0 else "white",
            edgecolor="#777777",
            hatch=None if d > 0 else "////",
            label=f"δ⁰ = {d:g}" + (" (no decay)" if d == 0 else ""),
        )
        for d in deltas
    ]
    counts = sorted({len(c.runs) for c in experiment.conditions})
    seeds = "/".join(map(str, counts)) + " seed" + ("" if counts == [1] else "s")
    legend = fig.legend(
        handles=handles,
        loc="outside lower center",
        ncols=len(handles),
        title=f"bars: mean over {seeds}; whiskers: ± 1 std; dots: one per seed",
        title_fontsize=8.5,
    )
    legend.get_title().set_color(NOTE_COLOUR)
    fig.suptitle(title, fontsize=12, fontweight="bold")
    return fig


# ---------------------------------------------------------------------------------------------
# Fig. 6: heatmaps
# ---------------------------------------------------------------------------------------------


def _heat_grid(
    conditions: Sequence[Condition], metric_id: str, sharing: bool, ns: list[int], gs: list[int]
) -> tuple[FloatArray, FloatArray]:
    """(mean, std) over seeds per (N, G) cell; NaN where there is no finished run (both) or
    one seed only (the std: no spread from one value)."""
    mean = np.full((len(ns), len(gs)), np.nan)  # (n_N, n_G)
    std = np.full((len(ns), len(gs)), np.nan)
    for c in conditions:
        if c.sharing != sharing:
            continue
        agg = aggregate(c, metric_id)
        if agg is not None:
            i, j = ns.index(c.value("env.n_agents")), gs.index(c.value("env.grid_size"))
            mean[i, j] = agg.mean
            std[i, j] = agg.std if agg.n > 1 else np.nan
    return mean, std


def heatmap_figure(experiment: ExperimentResults, metric_id: str, title: str) -> Figure:
    """Two heatmaps, with sharing (left) and without (right): rows N, columns G, one shared
    colour scale, every cell annotated with mean ± std over seeds (D²CBRL-DQN runs only)."""
    conditions = [c for c in experiment.conditions if c.algo == "d2cbrl"]
    ns = sorted({c.value("env.n_agents") for c in conditions})
    gs = sorted({c.value("env.grid_size") for c in conditions})
    grids = {s: _heat_grid(conditions, metric_id, s, ns, gs) for s in (True, False)}
    metric = METRICS[metric_id]
    if metric_id == "success_rate":
        norm = Normalize(0.0, 100.0)
    else:
        finite = np.concatenate([g[0][np.isfinite(g[0])] for g in grids.values()])
        low, high = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        norm = Normalize(low, high) if high > low else Normalize(low - 1.0, high + 1.0)
    cmap = mpl.colormaps["viridis"].with_extremes(bad="#ececec")
    fig = Figure(figsize=(2.6 + 1.9 * len(gs), 1.5 + 0.72 * len(ns)), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    image = None
    for ax, sharing in zip(axes, (True, False), strict=True):
        mean, std = grids[sharing]
        image = ax.imshow(np.ma.masked_invalid(mean), cmap=cmap, norm=norm, aspect="auto")
        for i in range(len(ns)):
            for j in range(len(gs)):
                if not np.isfinite(mean[i, j]):
                    ax.text(j, i, "—", ha="center", va="center", color="#888888", fontsize=9)
                    continue
                r, g, b, _ = cmap(norm(mean[i, j]))
                dark = 0.299 * r + 0.587 * g + 0.114 * b < 0.5
                unit = "%" if metric_id == "success_rate" else ""
                ax.text(
                    j,
                    i,
                    f"{mean[i, j]:.1f}{unit}"
                    + (f"\n± {std[i, j]:.1f}" if np.isfinite(std[i, j]) else ""),
                    ha="center",
                    va="center",
                    fontsize=8.5,
                    color="white" if dark else "#111111",
                )
        ax.set_xticks(range(len(gs)), [f"{g}×{g}" for g in gs])
        ax.set_yticks(range(len(ns)), [str(n) for n in ns])
        ax.set_xlabel("Grid size G")
        ax.grid(False)
        for spine in ax.spines.values():
            spine.set_visible(False)
        ax.tick_params(length=0)
        ax.set_title("with experience sharing" if sharing else "without experience sharing")
    axes[0].set_ylabel("Agents N")
    assert image is not None
    fig.colorbar(image, ax=list(axes), label=metric.label, shrink=0.95, pad=0.02)
    counts = sorted({len(c.runs) for c in conditions})
    if counts == [1]:
        cells = "each cell: one seed's value"
    else:
        cells = (
            f"each cell: mean ± std over {'/'.join(map(str, counts))} seeds (one seed: its value)"
        )
    fig.supxlabel(
        f"D²CBRL-DQN; {cells}; — : no finished run",
        fontsize=8.5,
        color=NOTE_COLOUR,
    )
    fig.suptitle(title, fontsize=12, fontweight="bold")
    return fig
