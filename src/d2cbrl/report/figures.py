"""Figures named after the paper's (Figs. 3–6), drawn from result files with matplotlib.

Only :class:`matplotlib.figure.Figure` is used, never ``pyplot``: no backend is selected and
no global figure state is touched, so importing this module changes nothing for other code.
Style settings apply inside :func:`write_figure` only (``matplotlib.rc_context``).

Per-episode curves (Figs. 3, 4, 5a): within a run, the mean over agents per episode; then a
centred moving average of :data:`SMOOTH_WINDOW` episodes (at most a tenth of a layout) that
never crosses a layout shift, so the drop at a shift stays sharp; then the mean over seeds,
shaded ± one sample std over seeds; one figure, or a panel per setting. Figs. 5 and 6 are in
:mod:`.paper_figures`.
Recovery per shift (every experiment, beyond the paper): per run the team's mean recovery at
each shift, then mean ± std over seeds, one line per condition.
Every algorithm has one colour in every figure (:data:`ALGO_COLOURS`, Okabe–Ito palette, safe
for colour-blind readers); conditions of one algorithm differ by line style.
"""

from __future__ import annotations

import io
import math
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import matplotlib as mpl
import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from d2cbrl import metrics
from d2cbrl.episodes import NON_NEGATIVE_COLUMNS
from d2cbrl.io import atomic_write_bytes
from d2cbrl.report.conditions import Condition, Run, algo_label

__all__ = [
    "ALGO_COLOURS",
    "DPI",
    "NOTE_COLOUR",
    "OTHER_COLOUR",
    "SMOOTH_WINDOW",
    "Curve",
    "ShiftCurve",
    "condition_curve",
    "corner_note",
    "curves_figure",
    "curves_subtitle",
    "draw_curves",
    "episode_means",
    "legend",
    "panels_figure",
    "recovery_figure",
    "recovery_panels_figure",
    "recovery_per_shift",
    "smooth_within_layouts",
    "smoothing_window",
    "write_figure",
]

#: Episodes in the centred moving average of the per-episode curves (odd, so it centres); at
#: most a tenth of a layout (:func:`smoothing_window`), so short layouts are not flattened.
SMOOTH_WINDOW = 9
#: Resolution of the PNGs.
DPI = 150

#: One colour per algorithm (and for D²CBRL-DQN without sharing), the same in every figure.
ALGO_COLOURS: dict[tuple[str, bool], str] = {
    ("idqn", True): "#D55E00",  # vermillion
    ("dqn_sh_cbr", True): "#0072B2",  # blue
    ("d2cbrl", True): "#009E73",  # bluish green
    ("d2cbrl", False): "#E69F00",  # orange
    ("shared_replay", True): "#CC79A7",  # reddish purple
    ("param_sharing", True): "#56B4E9",  # sky blue
}
OTHER_COLOUR = "#555555"
_LINE_STYLES = ("-", "--", ":", "-.")
_SHIFT_COLOUR = "#8c8c8c"
# Dashed reference lines (shifts, recovery ceilings): one style for every figure.
_REFERENCE_LINE: dict[str, Any] = {
    "color": _SHIFT_COLOUR,
    "ls": (0, (4, 3)),
    "lw": 0.9,
    "zorder": 1,
}
NOTE_COLOUR = "#555555"

# dict[Any, Any]: matplotlib types the keys as a Literal of every rc name.
_STYLE: dict[Any, Any] = {
    "font.size": 10,
    "axes.titlesize": 10,
    "axes.labelsize": 10,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": True,
    "grid.color": "#e6e6e6",
    "grid.linewidth": 0.7,
    "axes.axisbelow": True,
    "legend.fontsize": 9,
    "legend.frameon": False,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "figure.facecolor": "white",
    "savefig.facecolor": "white",
}

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


# ---------------------------------------------------------------------------------------------
# Per-episode curves
# ---------------------------------------------------------------------------------------------


def episode_means(run: Run, column: str) -> tuple[IntArray, FloatArray, IntArray]:
    """(episodes, mean of ``column`` over agents per episode, layout per episode), by episode."""
    table = run.table
    episodes, index = np.unique(table["episode"], return_inverse=True)
    counts = np.bincount(index, minlength=episodes.size)
    sums = np.bincount(index, weights=table[column].astype(np.float64), minlength=episodes.size)
    layouts = np.zeros(episodes.size, dtype=np.int64)
    layouts[index] = table["layout"]  # agents of an episode share its layout (metrics checks)
    return episodes.astype(np.int64), sums / counts, layouts


def smooth_within_layouts(values: FloatArray, layouts: IntArray, window: int) -> FloatArray:
    """Centred moving average of ``window`` (odd) points inside each run of equal ``layouts``.

    Near a segment's ends the window shrinks to the points available, so no value mixes two
    layouts and the first/last points of a segment stay close to the raw data.
    """
    if window < 1 or window % 2 == 0:
        raise ValueError(f"window must be an odd integer >= 1, got {window!r}")
    out = np.empty_like(values, dtype=np.float64)
    half = window // 2
    boundaries = np.flatnonzero(np.diff(layouts)) + 1
    for segment in np.split(np.arange(values.size), boundaries):
        x = values[segment].astype(np.float64)
        csum = np.concatenate(([0.0], np.cumsum(x)))
        i = np.arange(x.size)
        lo, hi = np.maximum(i - half, 0), np.minimum(i + half + 1, x.size)
        out[segment] = (csum[hi] - csum[lo]) / (hi - lo)
    return out


def smoothing_window(shift_every: int, cap: int = SMOOTH_WINDOW) -> int:
    """The largest odd window ≤ ``cap`` and ≤ a tenth of a layout (1: no smoothing)."""
    window = max(1, min(cap, shift_every // 10))
    return window if window % 2 == 1 else window - 1


class Curve(NamedTuple):
    """One condition's curve over episodes: mean over seeds and sample std (0 for one seed)."""

    episodes: IntArray  # (n_episodes,)
    mean: FloatArray  # (n_episodes,)
    std: FloatArray  # (n_episodes,)
    n: IntArray  # (n_episodes,) seeds with that episode


def condition_curve(condition: Condition, column: str, window: int = SMOOTH_WINDOW) -> Curve | None:
    """Mean over agents per episode, smoothed within layouts, then mean ± std over the seeds
    whose table has ``column`` (None if none has: files from before the column existed)."""
    per_seed = []
    for run in condition.runs:
        if run.table.has(column):
            episodes, values, layouts = episode_means(run, column)
            per_seed.append(pd.Series(smooth_within_layouts(values, layouts, window), episodes))
    if not per_seed:
        return None
    grid = pd.concat(per_seed, axis=1).sort_index()  # (n_episodes, n_seeds); NaN: no such episode
    return Curve(
        grid.index.to_numpy(np.int64),
        grid.mean(axis=1).to_numpy(np.float64),
        grid.std(axis=1, ddof=1).fillna(0.0).to_numpy(np.float64),  # one seed: 0
        grid.count(axis=1).to_numpy(np.int64),
    )


def _colour(condition: Condition) -> str:
    return ALGO_COLOURS.get((condition.algo, condition.sharing), OTHER_COLOUR)


def _line_styles(conditions: Sequence[Condition]) -> list[str]:
    """Solid for the first condition of each colour, then dashed, dotted, …"""
    seen: dict[str, int] = {}
    styles = []
    for condition in conditions:
        k = seen.get(_colour(condition), 0)
        seen[_colour(condition)] = k + 1
        styles.append(_LINE_STYLES[k % len(_LINE_STYLES)])
    return styles


def _shift_episodes(conditions: Sequence[Condition], last: int) -> list[int]:
    shifts = {
        k
        for c in conditions
        for k in range(c.config.env.shift_every, last + 1, c.config.env.shift_every)
    }
    return sorted(shifts)


def _seeds_text(n: int) -> str:
    return f"{n} seed" + ("" if n == 1 else "s")


def _legend_label(condition: Condition, seed_counts: set[int]) -> str:
    """The condition's label, with its seed count when the conditions' counts differ."""
    if len(seed_counts) > 1:
        return f"{condition.label} ({_seeds_text(len(condition.runs))})"
    return condition.label


def _titles(fig: Figure, ax: Axes, title: str, subtitle: str) -> None:
    fig.suptitle(title, fontsize=12, fontweight="bold")
    ax.set_title(subtitle, fontsize=8.5, color=NOTE_COLOUR)


def _legend_below(fig: Figure, handles: list[Any], labels: list[str], per_row: int) -> None:
    """A legend under the axes: one row for up to four entries, else ``per_row`` entries a row,
    filled row by row (matplotlib fills columns first, so the entries are reordered)."""
    ncols = len(labels) if len(labels) <= 4 else per_row
    rows = math.ceil(len(labels) / ncols)
    order = [
        r * ncols + c for c in range(ncols) for r in range(rows) if r * ncols + c < len(labels)
    ]
    fig.legend(
        [handles[i] for i in order],
        [labels[i] for i in order],
        loc="outside lower center",
        ncols=ncols,
        handlelength=2.6,
    )


def draw_curves(
    ax: Axes,
    conditions: Sequence[Condition],
    column: str,
    window: int,
    labelled: bool,
    label_of: Callable[[Condition], str] | None = None,
) -> int:
    """One curve per condition (those with ``column``) and the shift lines; the last episode.
    ``label_of``: each curve's legend label (default: the condition's, with its seed count
    where the conditions' counts differ)."""
    last = 0
    seed_counts = {len(c.runs) for c in conditions}
    for condition, style in zip(conditions, _line_styles(conditions), strict=True):
        curve = condition_curve(condition, column, window)
        if curve is None:
            continue
        colour = _colour(condition)
        label = _legend_label(condition, seed_counts) if label_of is None else label_of(condition)
        ax.plot(
            curve.episodes,
            curve.mean,
            color=colour,
            ls=style,
            lw=1.6,
            label=label if labelled else None,
            zorder=3,
        )
        if np.any(curve.n > 1):
            lower = curve.mean - curve.std
            upper = curve.mean + curve.std
            if column in NON_NEGATIVE_COLUMNS:  # a band below 0 steps or cases is meaningless
                lower = np.maximum(lower, 0.0)
            if column == "success":  # nor a success rate above 1
                upper = np.minimum(upper, 1.0)
            ax.fill_between(
                curve.episodes,
                lower,
                upper,
                color=colour,
                alpha=0.16,
                lw=0,
                zorder=2,
            )
        last = max(last, int(curve.episodes[-1]))
    for i, shift in enumerate(_shift_episodes(conditions, last)):
        ax.axvline(
            shift,
            **_REFERENCE_LINE,
            label="layout shift" if i == 0 and labelled else None,
        )
    ax.set_xlim(0, max(last, 1))
    ax.set_xlabel("Episode")
    return last


def curves_subtitle(conditions: Sequence[Condition], window: int) -> str:
    seed_counts = {len(c.runs) for c in conditions}
    seeds = _seeds_text(seed_counts.pop()) if len(seed_counts) == 1 else "seeds"
    subtitle = f"Mean over agents and {seeds}; shaded: ± 1 std over seeds"
    if window > 1:
        subtitle += f"; {window}-episode moving average within each layout"
    return subtitle


def legend(fig: Figure, ax: Axes, conditions: Sequence[Condition]) -> None:
    # Several conditions per colour (Fig. 5a: δ⁰ variants): one algorithm per legend row.
    per_colour = max(Counter(_colour(c) for c in conditions).values())
    _legend_below(fig, *ax.get_legend_handles_labels(), per_row=min(max(per_colour, 2), 4))


def corner_note(ax: Axes, note: str) -> None:
    ax.text(
        0.99,
        0.02,
        note,
        transform=ax.transAxes,
        ha="right",
        va="bottom",
        fontsize=8,
        color=NOTE_COLOUR,
        bbox={"boxstyle": "round,pad=0.35", "fc": "white", "ec": "#cccccc", "lw": 0.6},
        zorder=4,
    )


def curves_figure(
    conditions: Sequence[Condition],
    column: str,
    *,
    title: str,
    ylabel: str,
    window: int | None = None,
    note: str | None = None,
) -> Figure:
    """Per-episode curves of ``column`` (an episodes.csv column), one per condition, with
    dashed vertical lines at the layout shifts. ``window`` defaults to
    :func:`smoothing_window` of the shortest layout."""
    if window is None:
        window = smoothing_window(min(c.config.env.shift_every for c in conditions))
    fig = Figure(figsize=(7.5, 4.6), layout="constrained")
    ax = fig.add_subplot()
    draw_curves(ax, conditions, column, window, labelled=True)
    ax.set_ylabel(ylabel)
    _titles(fig, ax, title, curves_subtitle(conditions, window))
    legend(fig, ax, conditions)
    if note:
        corner_note(ax, note)
    return fig


def _panel_grid(
    panels: Mapping[str, Sequence[Condition]],
    draw: Callable[[Axes, Sequence[Condition], bool, Callable[[Condition], str]], object],
    ylabel: str,
    title: str,
    panel_height: float,
) -> Figure:
    """A panel per setting (two a row, a shared y axis), each drawn by ``draw(ax, conditions,
    labelled, label_of)`` with learner names as labels; one legend, from the first panel."""
    ncols = min(len(panels), 2)
    nrows = math.ceil(len(panels) / ncols)
    fig = Figure(figsize=(5.2 * ncols, panel_height * nrows + 1.0), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, sharey=True).ravel()
    for i, (ax, (setting, conditions)) in enumerate(zip(axes, panels.items(), strict=False)):
        draw(ax, conditions, i == 0, lambda c: algo_label(c.algo, c.sharing))
        ax.set_title(setting, fontsize=10)
        if i % ncols == 0:
            ax.set_ylabel(ylabel)
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    fig.suptitle(title, fontsize=11, fontweight="bold")
    handles, labels = axes[0].get_legend_handles_labels()
    _legend_below(fig, handles, labels, per_row=4)
    return fig


def panels_figure(
    panels: Mapping[str, Sequence[Condition]],
    column: str,
    *,
    title: str,
    ylabel: str,
) -> Figure:
    """Per-episode curves of ``column``, a panel per setting (two panels a row, a shared y
    axis), a curve per learner in each — the same colour for a learner in every panel, one
    legend. The moving average's window is that of the shortest layout of all panels."""
    every = [c for conditions in panels.values() for c in conditions]
    window = smoothing_window(min(c.config.env.shift_every for c in every))
    return _panel_grid(
        panels,
        lambda ax, conditions, labelled, label_of: draw_curves(
            ax, conditions, column, window, labelled, label_of
        ),
        ylabel,
        f"{title}\n{curves_subtitle(every, window)}",
        panel_height=3.2,
    )


# ---------------------------------------------------------------------------------------------
# Recovery per shift (docs/design.md#adaptation)
# ---------------------------------------------------------------------------------------------


class ShiftCurve(NamedTuple):
    """One condition's recovery at each shift: mean over seeds and sample std (0: one seed)."""

    shift: IntArray  # (n_shifts,) the layout index the shift starts: 1, 2, …
    mean: FloatArray  # (n_shifts,) episodes to recover
    std: FloatArray  # (n_shifts,)
    n: IntArray  # (n_shifts,) seeds with that shift


def recovery_per_shift(condition: Condition) -> ShiftCurve | None:
    """Per run, the mean over agents of :func:`d2cbrl.metrics.adaptation_after_shift`'s
    recovery at each shift (censored pairs at the layout's length); then mean ± std over the
    seeds that reached the shift. None when no run has a shift."""
    per_seed = []
    for run in condition.runs:
        means = metrics.shift_means(metrics.adaptation_after_shift(run.table))
        if means.layout.size:
            per_seed.append(pd.Series(means.recovery, means.layout))
    if not per_seed:
        return None
    grid = pd.concat(per_seed, axis=1).sort_index()  # (n_shifts, n_seeds); NaN: not reached
    return ShiftCurve(
        grid.index.to_numpy(np.int64),
        grid.mean(axis=1).to_numpy(np.float64),
        grid.std(axis=1, ddof=1).fillna(0.0).to_numpy(np.float64),
        grid.count(axis=1).to_numpy(np.int64),
    )


def _draw_recovery(
    ax: Axes,
    conditions: Sequence[Condition],
    labelled: bool,
    label_of: Callable[[Condition], str] | None = None,
) -> None:
    """Recovery per shift, a line per condition (± 1 std band), and the reference lines."""
    window = metrics.RECOVERY_WINDOW
    seed_counts = {len(c.runs) for c in conditions}
    last = 1
    for condition, style in zip(conditions, _line_styles(conditions), strict=True):
        curve = recovery_per_shift(condition)
        if curve is None:
            continue
        colour = _colour(condition)
        label = _legend_label(condition, seed_counts) if label_of is None else label_of(condition)
        ax.plot(curve.shift, curve.mean, color=colour, ls=style, lw=1.6, marker="o", ms=4)
        ax.lines[-1].set(label=label if labelled else None, zorder=3)
        if np.any(curve.n > 1):
            # no recovery is faster than the window or slower than the layout's length
            ceiling = condition.config.env.shift_every
            ax.fill_between(
                curve.shift,
                np.maximum(curve.mean - curve.std, min(window, ceiling)),
                np.minimum(curve.mean + curve.std, ceiling),
                color=colour,
                alpha=0.16,
                lw=0,
                zorder=2,
            )
        last = max(last, int(curve.shift[-1]))
    ceilings = sorted({c.config.env.shift_every for c in conditions})
    for i, length in enumerate(ceilings):
        ax.axhline(
            length,
            **_REFERENCE_LINE,
            label="never recovered (layout length)" if i == 0 and labelled else None,
        )
    ax.axhline(window, color=_SHIFT_COLOUR, ls=":", lw=0.9, zorder=1,
               label="earliest (window)" if labelled else None)  # fmt: skip
    ax.set_xlim(0.5, last + 0.5)
    ax.set_xticks(range(1, last + 1))
    ax.set_ylim(0, max(ceilings) * 1.05)
    ax.set_xlabel("Shift (layout index)")


def _recovery_subtitle(conditions: Sequence[Condition]) -> str:
    seed_counts = {len(c.runs) for c in conditions}
    seeds = _seeds_text(seed_counts.pop()) if len(seed_counts) == 1 else "seeds"
    return (
        f"Episodes until the success rate over {metrics.RECOVERY_WINDOW} episodes reaches "
        f"{metrics.RECOVERY_THRESHOLD:g}; mean over agents and {seeds}, shaded ± 1 std"
    )


def recovery_figure(conditions: Sequence[Condition], title: str) -> Figure:
    """Recovery after each shift, one line per condition (mean ± 1 std over seeds as a band),
    with the earliest possible value (the window) and the censoring ceiling (the layout's
    length) as reference lines."""
    fig = Figure(figsize=(7.5, 4.6), layout="constrained")
    ax = fig.add_subplot()
    _draw_recovery(ax, conditions, labelled=True)
    ax.set_ylabel("Recovery (episodes)")
    _titles(fig, ax, title, _recovery_subtitle(conditions))
    legend(fig, ax, conditions)
    return fig


def recovery_panels_figure(panels: Mapping[str, Sequence[Condition]], title: str) -> Figure:
    """:func:`recovery_figure` with a panel per setting (two a row, a shared y axis) and a line
    per learner in each, one legend."""
    every = [c for conditions in panels.values() for c in conditions]
    return _panel_grid(
        panels,
        _draw_recovery,
        "Recovery (episodes)",
        f"{title}\n{_recovery_subtitle(every)}",
        panel_height=3.0,
    )


# ---------------------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------------------


def write_figure(make: Callable[[], Figure], out_dir: Path, name: str) -> list[Path]:
    """Draw ``make()`` in the report style and write ``<name>.png`` (DPI) and ``<name>.pdf``
    atomically; PDF metadata carry no creation date, so the same data give the same bytes.

    The constrained layout is computed once, in the PNG's draw (at its DPI), and the PDF keeps
    it: two draws in all, where a ``savefig`` per file with the layout engine on would lay the
    figure out twice."""
    out = Path(out_dir)
    with mpl.rc_context(_STYLE):
        fig = make()
        fig.set_dpi(DPI)
        png = _save(fig, out / f"{name}.png", {"Software": None})  # its draw lays the figure out
        with mpl.rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
            fig.set_layout_engine(None)  # no engine (not "none"'s placeholder): no second layout
        pdf = _save(fig, out / f"{name}.pdf", {"CreationDate": None})
    return [png, pdf]


def _save(fig: Figure, path: Path, metadata: dict[str, Any]) -> Path:
    """``fig`` written to ``path`` atomically, in the format its suffix names, at DPI."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix[1:], dpi=DPI, metadata=metadata)
    atomic_write_bytes(path, buffer.getvalue())
    return path
