"""The paper's metrics, computed from the episode table (paper §VI-A; DESIGN §3).

The training loop logs one row per agent and episode with exactly the columns of
:data:`EPISODE_COLUMNS`. This module turns such a table into the numbers of the
paper's Tables I/II and figures, and aggregates them over seeds:

===============================  ===========================================================
metric                           definition (per run)
===============================  ===========================================================
:func:`average_reward`           mean episode return over all (agent, episode) rows
:func:`success_rate`             fraction of (agent, episode) rows that reached the target
:func:`steps_to_convergence`     per (agent, layout): env steps before the first run of W good
                                 episodes (success and length ≤ 2 × shortest path)
:func:`recovery_after_shift`     per (agent, layout ≥ 1): episodes from the shift until the
                                 rolling success rate over W episodes first reaches 0.8
:func:`stored_cases`             mean case-base size over all rows
===============================  ===========================================================

Over seeds: :func:`mean_std` (the paper's "±"), :func:`iqm` and :func:`bootstrap_ci`
(rliable's interquartile mean with a percentile-bootstrap confidence interval).

A *table* is either a sequence of rows (mappings column → number, as written by the
training loop or returned by :func:`read_episodes_csv`) or the dict of columns returned
by :func:`table_to_arrays`. Only numpy is used.
"""

from __future__ import annotations

import csv
import io
import math
import numbers
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple, TypeAlias

import numpy as np
import numpy.typing as npt

from d2cbrl.io import atomic_write_bytes

__all__ = [
    "EPISODE_COLUMNS",
    "FLOAT_COLUMNS",
    "INT_COLUMNS",
    "NON_NEGATIVE_COLUMNS",
    "Convergence",
    "ConvergenceSummary",
    "EpisodeArrays",
    "EpisodeRow",
    "EpisodeTable",
    "Recovery",
    "RecoverySummary",
    "SeedAggregate",
    "aggregate_over_seeds",
    "append_episode_rows",
    "average_episode_length",
    "average_recovery_after_shift",
    "average_reward",
    "average_steps_to_convergence",
    "bootstrap_ci",
    "iqm",
    "mean_std",
    "per_agent_average_reward",
    "per_agent_success_rate",
    "read_episodes_csv",
    "recovery_after_shift",
    "steps_to_convergence",
    "stored_cases",
    "success_rate",
    "summarize",
    "table_to_arrays",
    "total_steps",
    "trim_mean",
    "write_episodes_csv",
]

# ---------------------------------------------------------------------------------------------
# The episode table
# ---------------------------------------------------------------------------------------------

#: The columns of the episode table, in file order (one row per agent and episode).
EPISODE_COLUMNS: tuple[str, ...] = (
    "episode",
    "agent",
    "return",
    "length",
    "success",
    "collisions",
    "case_collisions",
    "n_random",
    "n_case",
    "n_dqn",
    "cases_reused",
    "case_base_size",
    "team_case_base_size",
    "messages_sent",
    "messages_received",
    "epsilon_case",
    "epsilon_dqn",
    "layout",
    "shortest_path",
)

#: Columns holding real numbers; written with ``repr`` so that a CSV round trip is exact.
#: ``return`` is real so that reward shaping other than the paper's integers stays loggable.
FLOAT_COLUMNS: frozenset[str] = frozenset({"return", "epsilon_case", "epsilon_dqn"})

#: Columns holding integers (counts, indices, 0/1 flags).
INT_COLUMNS: frozenset[str] = frozenset(EPISODE_COLUMNS) - FLOAT_COLUMNS

#: Columns that can never be negative: every one but the episode return.
NON_NEGATIVE_COLUMNS: frozenset[str] = frozenset(EPISODE_COLUMNS) - {"return"}

_COLUMN_SET = frozenset(EPISODE_COLUMNS)

EpisodeRow: TypeAlias = Mapping[str, int | float]
#: Column name → 1-D array (int64 for :data:`INT_COLUMNS`, float64 for :data:`FLOAT_COLUMNS`).
EpisodeArrays: TypeAlias = dict[str, npt.NDArray[Any]]
#: What every metric accepts: rows, or columns as returned by :func:`table_to_arrays`.
EpisodeTable: TypeAlias = Sequence[EpisodeRow] | Mapping[str, npt.ArrayLike]

IntArray: TypeAlias = npt.NDArray[np.int64]
FloatArray: TypeAlias = npt.NDArray[np.float64]
BoolArray: TypeAlias = npt.NDArray[np.bool_]


def _check_column_names(names: set[str] | frozenset[str], where: str) -> None:
    """Raise a ValueError naming the first missing or unknown column."""
    missing = [c for c in EPISODE_COLUMNS if c not in names]
    if missing:
        raise ValueError(f"{where}: missing column {missing[0]!r} (missing: {missing})")
    extra = sorted(names - _COLUMN_SET)
    if extra:
        raise ValueError(f"{where}: unknown column {extra[0]!r} (unknown: {extra})")


def _check_row(row: object, index: int) -> None:
    """Raise a ValueError unless ``row`` is a mapping with exactly :data:`EPISODE_COLUMNS`."""
    if not isinstance(row, Mapping):
        raise ValueError(f"row {index} must be a mapping column -> value, got {row!r}")
    # Same size and every column present means no unknown column either.
    if len(row) != len(EPISODE_COLUMNS) or not all(c in row for c in EPISODE_COLUMNS):
        _check_column_names(set(row), f"row {index}")


def _as_column(name: str, values: npt.ArrayLike) -> npt.NDArray[Any]:
    """One column as a 1-D int64 or float64 array; integral floats are accepted in int columns."""
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise ValueError(f"column {name!r} must be 1-D, got shape {arr.shape}")
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"column {name!r} must be numeric, got dtype {arr.dtype}")
    if name in FLOAT_COLUMNS:
        return arr.astype(np.float64)
    if arr.dtype.kind == "f":
        bad = np.flatnonzero(~np.isfinite(arr) | (arr != np.round(arr)))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"column {name!r} must hold integers, got {arr[i]!r} at row {i}")
    return arr.astype(np.int64)


def table_to_arrays(rows: Sequence[EpisodeRow]) -> EpisodeArrays:
    """Turn rows into one 1-D array per column of :data:`EPISODE_COLUMNS`.

    Every row must have exactly these columns (ValueError naming the first missing or
    unknown column and the row). Int columns become int64 (integral floats and bools are
    accepted), float columns float64. An empty sequence gives empty arrays.
    """
    for i, row in enumerate(rows):
        _check_row(row, i)
    return {name: _as_column(name, [row[name] for row in rows]) for name in EPISODE_COLUMNS}


def _arrays_from(table: EpisodeTable) -> EpisodeArrays:
    """Rows or columns → validated column arrays of equal length (may be empty)."""
    if isinstance(table, Mapping):
        _check_column_names(set(table), "table")
        arrays = {name: _as_column(name, table[name]) for name in EPISODE_COLUMNS}
        lengths = {name: arr.shape[0] for name, arr in arrays.items()}
        if len(set(lengths.values())) > 1:
            raise ValueError(f"table columns differ in length: {lengths}")
        return arrays
    if isinstance(table, str | bytes) or not isinstance(table, Sequence):
        raise ValueError(f"table must be a sequence of rows or a mapping of columns, got {table!r}")
    return table_to_arrays(table)


def _checked_table(table: EpisodeTable) -> EpisodeArrays:
    """Column arrays of a non-empty, well-formed table.

    Well-formed: one row per (agent, episode) and every agent has a row in every episode;
    all agents of an episode share its layout; ``success`` ∈ {0, 1}; ``length`` and
    ``shortest_path`` ≥ 0.
    """
    a = _arrays_from(table)
    n_rows = a["episode"].shape[0]
    if n_rows == 0:
        raise ValueError("table is empty: no (agent, episode) rows")
    bad = np.flatnonzero((a["success"] != 0) & (a["success"] != 1))
    if bad.size:
        raise ValueError(
            f"column 'success' must be 0 or 1, got {a['success'][bad[0]]} at row {bad[0]}"
        )
    for name in ("length", "shortest_path"):
        bad = np.flatnonzero(a[name] < 0)
        if bad.size:
            raise ValueError(f"column {name!r} must be >= 0, got {a[name][bad[0]]} at row {bad[0]}")
    pairs = np.stack([a["agent"], a["episode"]], axis=1)  # (n_rows, 2)
    unique_pairs, counts = np.unique(pairs, axis=0, return_counts=True)
    if np.any(counts > 1):
        agent, episode = unique_pairs[np.argmax(counts > 1)]
        raise ValueError(f"table has more than one row for agent {agent} in episode {episode}")
    agents = np.unique(a["agent"])
    episodes, episode_index = np.unique(a["episode"], return_inverse=True)
    if n_rows != agents.size * episodes.size:
        raise ValueError(
            f"table is not rectangular: {n_rows} rows for {agents.size} agents × "
            f"{episodes.size} episodes (every agent needs a row in every episode)"
        )
    layout_min = np.full(episodes.size, np.iinfo(np.int64).max, dtype=np.int64)
    layout_max = np.full(episodes.size, np.iinfo(np.int64).min, dtype=np.int64)
    np.minimum.at(layout_min, episode_index, a["layout"])
    np.maximum.at(layout_max, episode_index, a["layout"])
    mixed = np.flatnonzero(layout_min != layout_max)
    if mixed.size:
        raise ValueError(f"agents disagree on the layout of episode {episodes[mixed[0]]}")
    return a


def _agent_layout_groups(a: EpisodeArrays) -> Iterator[tuple[int, int, IntArray]]:
    """Yield (agent, layout, row indices in episode order) for each (agent, layout) pair.

    Pairs come sorted by agent, then layout index.
    """
    order = np.lexsort((a["episode"], a["layout"], a["agent"]))  # sort by agent, layout, episode
    agent, layout = a["agent"][order], a["layout"][order]
    starts = np.flatnonzero(
        np.concatenate(([True], (agent[1:] != agent[:-1]) | (layout[1:] != layout[:-1])))
    )
    ends = np.append(starts[1:], order.size)
    for start, end in zip(starts, ends, strict=True):
        yield int(agent[start]), int(layout[start]), order[start:end]


# ---------------------------------------------------------------------------------------------
# Argument checks
# ---------------------------------------------------------------------------------------------


def _check_window(window: int, name: str = "window") -> None:
    if isinstance(window, bool) or not isinstance(window, numbers.Integral) or window < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {window!r}")


def _check_real(value: float, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return float(value)


def _check_threshold(threshold: float, name: str = "threshold") -> None:
    if not 0.0 < _check_real(threshold, name) <= 1.0:
        raise ValueError(f"{name} must be in (0, 1], got {threshold!r}")


def _check_length_factor(length_factor: float) -> None:
    if _check_real(length_factor, "length_factor") <= 0.0:
        raise ValueError(f"length_factor must be > 0, got {length_factor!r}")


# ---------------------------------------------------------------------------------------------
# Per-run metrics
# ---------------------------------------------------------------------------------------------


def average_reward(table: EpisodeTable) -> float:
    """Average Reward (paper §VI-A (i)): mean of ``return`` over all (agent, episode) rows."""
    return float(np.mean(_checked_table(table)["return"]))


def success_rate(table: EpisodeTable) -> float:
    """Average Success Rate (paper §VI-A (iii)): fraction of (agent, episode) rows with success."""
    return float(np.mean(_checked_table(table)["success"]))


def stored_cases(table: EpisodeTable) -> float:
    """Stored cases (paper Fig. 5): mean ``case_base_size`` over all (agent, episode) rows.

    ``case_base_size`` is the size of the case base the agent uses at episode end, so with
    ``dqn_sh_cbr`` every agent reports the one shared base.
    """
    return float(np.mean(_checked_table(table)["case_base_size"]))


def stored_cases_team(table: EpisodeTable) -> float:
    """Stored cases of the whole team: mean ``team_case_base_size`` over episodes (the one
    shared base of ``dqn_sh_cbr``, the sum of the N own bases of ``d2cbrl``)."""
    a = _checked_table(table)
    first_agent = a["agent"] == a["agent"].min()  # the team count repeats on every agent's row
    return float(np.mean(a["team_case_base_size"][first_agent]))


def average_episode_length(table: EpisodeTable) -> float:
    """Mean ``length`` (steps an agent was active) over all (agent, episode) rows."""
    return float(np.mean(_checked_table(table)["length"]))


def total_steps(table: EpisodeTable) -> int:
    """Environment steps of the run: per episode the longest agent ``length``, summed."""
    a = _checked_table(table)
    episodes, episode_index = np.unique(a["episode"], return_inverse=True)
    longest = np.zeros(episodes.size, dtype=np.int64)  # (n_episodes,)
    np.maximum.at(longest, episode_index, a["length"])
    return int(longest.sum())


def _per_agent_mean(a: EpisodeArrays, column: str) -> FloatArray:
    """Mean of ``column`` per agent, agents in ascending index order."""
    agents, agent_index = np.unique(a["agent"], return_inverse=True)
    sums = np.bincount(agent_index, weights=a[column].astype(np.float64), minlength=agents.size)
    return sums / np.bincount(agent_index, minlength=agents.size)


def per_agent_average_reward(table: EpisodeTable) -> FloatArray:
    """Mean ``return`` over episodes for each agent, in ascending agent index order."""
    return _per_agent_mean(_checked_table(table), "return")


def per_agent_success_rate(table: EpisodeTable) -> FloatArray:
    """Fraction of successful episodes for each agent, in ascending agent index order."""
    return _per_agent_mean(_checked_table(table), "success")


class Convergence(NamedTuple):
    """Steps to convergence per (agent, layout) pair, sorted by agent then layout."""

    agent: IntArray  # (n_pairs,)
    layout: IntArray  # (n_pairs,)
    steps: IntArray  # (n_pairs,) the agent's env steps in the layout before convergence
    converged: BoolArray  # (n_pairs,) False: never converged, ``steps`` = all its steps there


class ConvergenceSummary(NamedTuple):
    """Average Steps to Convergence and how many (agent, layout) pairs never converged."""

    mean: float
    unconverged: int


def _first_stable_run(good: BoolArray, window: int) -> int | None:
    """Index of the first episode that starts ``window`` consecutive good episodes, or None.

    A run that would extend past the last episode does not count.
    """
    if good.size < window:
        return None
    done = np.concatenate(([0], np.cumsum(good)))  # done[i] = good episodes among the first i
    full = (done[window:] - done[:-window]) == window  # (n - window + 1,) run starting at i
    hits = np.flatnonzero(full)
    return int(hits[0]) if hits.size else None


def steps_to_convergence(
    table: EpisodeTable, window: int = 10, length_factor: float = 2.0
) -> Convergence:
    """Steps to convergence (paper §VI-A (ii), made precise in DESIGN §3), per (agent, layout).

    An episode is *good* when it succeeded and ``length ≤ length_factor × shortest_path``.
    Within each layout, for each agent (its episodes in order), the layout converged at the
    first episode that starts ``window`` consecutive good episodes, all inside the layout;
    ``steps`` is the sum of the agent's ``length`` over the layout's episodes before that
    one (0 when the run starts at the layout's first episode). A pair that never converges
    gets ``steps`` = all the agent's steps in the layout and ``converged`` = False.
    """
    _check_window(window)
    _check_length_factor(length_factor)
    a = _checked_table(table)
    good = (a["success"] == 1) & (a["length"] <= length_factor * a["shortest_path"])
    agents: list[int] = []
    layouts: list[int] = []
    steps: list[int] = []
    converged: list[bool] = []
    for agent, layout, rows in _agent_layout_groups(a):
        start = _first_stable_run(good[rows], window)
        lengths = a["length"][rows]
        agents.append(agent)
        layouts.append(layout)
        steps.append(int(lengths.sum() if start is None else lengths[:start].sum()))
        converged.append(start is not None)
    return Convergence(
        agent=np.array(agents, dtype=np.int64),
        layout=np.array(layouts, dtype=np.int64),
        steps=np.array(steps, dtype=np.int64),
        converged=np.array(converged, dtype=np.bool_),
    )


def average_steps_to_convergence(
    table: EpisodeTable, window: int = 10, length_factor: float = 2.0
) -> ConvergenceSummary:
    """Average Steps to Convergence: mean of :func:`steps_to_convergence` over all (agent,
    layout) pairs (unconverged pairs count all their steps), and the unconverged count."""
    result = steps_to_convergence(table, window=window, length_factor=length_factor)
    return ConvergenceSummary(
        mean=float(np.mean(result.steps)), unconverged=int(np.sum(~result.converged))
    )


class Recovery(NamedTuple):
    """Recovery after a shift per (agent, layout ≥ 1) pair, sorted by agent then layout."""

    agent: IntArray  # (n_pairs,)
    layout: IntArray  # (n_pairs,)
    episodes: IntArray  # (n_pairs,) episodes since the shift, the recovering one included
    censored: BoolArray  # (n_pairs,) True: never recovered, ``episodes`` = the layout's length


class RecoverySummary(NamedTuple):
    """Mean recovery after a shift (None without a shift) and the number of censored pairs."""

    mean: float | None
    censored: int


def _episodes_to_recover(success: IntArray, window: int, threshold: float) -> int | None:
    """Episodes until the success rate over the last ``window`` first reaches ``threshold``.

    Only full windows count, so the earliest value is ``window``; None if never.
    """
    if success.size < window:
        return None
    done = np.concatenate(([0], np.cumsum(success)))
    rate = (done[window:] - done[:-window]) / window  # rate[j]: episodes j .. j + window - 1
    hits = np.flatnonzero(rate >= threshold)
    return int(hits[0]) + window if hits.size else None


def recovery_after_shift(table: EpisodeTable, window: int = 10, threshold: float = 0.8) -> Recovery:
    """Recovery after a shift (DESIGN §3), per agent and layout k ≥ 1.

    Layout k ≥ 1 starts with a distributional shift. Over the agent's episodes of that
    layout, in order, the rolling success rate is the mean ``success`` of the last
    ``window`` episodes of the layout (full windows only). ``episodes`` is m, the number of
    episodes since the shift (the first episode of the layout is 1) at which that rate first
    reaches ``threshold``; the earliest possible m is ``window``. A pair that never recovers
    is censored at the layout's length in episodes. Layout 0 (no shift before it) is left out.
    """
    _check_window(window)
    _check_threshold(threshold)
    a = _checked_table(table)
    agents: list[int] = []
    layouts: list[int] = []
    episodes: list[int] = []
    censored: list[bool] = []
    for agent, layout, rows in _agent_layout_groups(a):
        if layout < 1:
            continue
        m = _episodes_to_recover(a["success"][rows], window, threshold)
        agents.append(agent)
        layouts.append(layout)
        episodes.append(rows.size if m is None else m)
        censored.append(m is None)
    return Recovery(
        agent=np.array(agents, dtype=np.int64),
        layout=np.array(layouts, dtype=np.int64),
        episodes=np.array(episodes, dtype=np.int64),
        censored=np.array(censored, dtype=np.bool_),
    )


def average_recovery_after_shift(
    table: EpisodeTable, window: int = 10, threshold: float = 0.8
) -> RecoverySummary:
    """Mean of :func:`recovery_after_shift` over (agent, layout ≥ 1) pairs, censored values
    included at the layout's length; None when the table holds no shift."""
    result = recovery_after_shift(table, window=window, threshold=threshold)
    mean = float(np.mean(result.episodes)) if result.episodes.size else None
    return RecoverySummary(mean=mean, censored=int(np.sum(result.censored)))


def summarize(
    table: EpisodeTable,
    *,
    convergence_window: int = 10,
    length_factor: float = 2.0,
    recovery_window: int = 10,
    recovery_threshold: float = 0.8,
) -> dict[str, Any]:
    """All per-run metrics as a JSON-ready dict (plain float/int/None/list; for summary.json).

    Keys: ``average_reward``, ``success_rate``, ``average_steps_to_convergence``,
    ``unconverged_layouts`` ((agent, layout) pairs), ``recovery_after_shift`` (None without
    a shift), ``censored_recoveries``, ``stored_cases``, ``n_episodes``, ``n_agents``,
    ``total_steps``, and per agent (ascending index) ``per_agent_average_reward`` and
    ``per_agent_success_rate``.
    """
    _check_window(convergence_window, "convergence_window")
    _check_length_factor(length_factor)
    _check_window(recovery_window, "recovery_window")
    _check_threshold(recovery_threshold, "recovery_threshold")
    a = _checked_table(table)
    convergence = average_steps_to_convergence(a, convergence_window, length_factor)
    recovery = average_recovery_after_shift(a, recovery_window, recovery_threshold)
    return {
        "average_reward": average_reward(a),
        "success_rate": success_rate(a),
        "average_steps_to_convergence": convergence.mean,
        "unconverged_layouts": convergence.unconverged,
        "recovery_after_shift": recovery.mean,
        "censored_recoveries": recovery.censored,
        "stored_cases": stored_cases(a),
        "stored_cases_team": stored_cases_team(a),
        "n_episodes": int(np.unique(a["episode"]).size),
        "n_agents": int(np.unique(a["agent"]).size),
        "total_steps": total_steps(a),
        "per_agent_average_reward": [float(v) for v in _per_agent_mean(a, "return")],
        "per_agent_success_rate": [float(v) for v in _per_agent_mean(a, "success")],
    }


# ---------------------------------------------------------------------------------------------
# Aggregation over seeds
# ---------------------------------------------------------------------------------------------


def _as_values(values: npt.ArrayLike, name: str = "values") -> FloatArray:
    """A non-empty, finite 1-D float64 vector, or ValueError naming ``name``."""
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be real numbers: {exc}") from exc
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def mean_std(values: npt.ArrayLike) -> tuple[float, float]:
    """Mean and *sample* standard deviation (ddof = 1) over seeds: the paper's "mean ± std".

    Tables I/II do not say which std they report; the sample std is the usual choice for
    five seeds. With a single value the std is 0.0.
    """
    arr = _as_values(values)
    std = float(np.std(arr, ddof=1)) if arr.size > 1 else 0.0
    return float(np.mean(arr)), std


def trim_mean(values: npt.ArrayLike, proportion_to_cut: float) -> float:
    """``scipy.stats.trim_mean(values, proportion_to_cut)`` in numpy.

    Sort, drop ``int(proportion_to_cut × n)`` values from each end, average the rest.
    """
    arr = _as_values(values)
    p = _check_real(proportion_to_cut, "proportion_to_cut")
    if not 0.0 <= p < 0.5:
        raise ValueError(f"proportion_to_cut must be in [0, 0.5), got {proportion_to_cut!r}")
    cut = int(p * arr.size)  # scipy truncates, so it cuts conservatively
    return float(np.mean(np.sort(arr)[cut : arr.size - cut]))


def iqm(values: npt.ArrayLike) -> float:
    """Interquartile mean as in rliable: ``trim_mean(values, 0.25)`` (middle 50 %)."""
    return trim_mean(values, 0.25)


def bootstrap_ci(
    values: npt.ArrayLike,
    statistic: Callable[[FloatArray], float],
    rng: np.random.Generator,
    n_resamples: int = 2000,
    confidence: float = 0.95,
) -> tuple[float, float]:
    """Percentile-bootstrap confidence interval of ``statistic`` over ``values``.

    Draws ``n_resamples`` resamples of len(values) with replacement from ``rng`` and returns
    the (1 − confidence)/2 and (1 + confidence)/2 quantiles (numpy's linear interpolation)
    of the statistic over the resamples.
    """
    arr = _as_values(values)
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    _check_window(n_resamples, "n_resamples")
    if not 0.0 < _check_real(confidence, "confidence") < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    resamples = arr[rng.integers(0, arr.size, size=(n_resamples, arr.size))]  # (n_res, n)
    stats = np.array([statistic(sample) for sample in resamples], dtype=np.float64)
    alpha = 1.0 - confidence
    low, high = np.quantile(stats, [alpha / 2.0, 1.0 - alpha / 2.0])
    return float(low), float(high)


class SeedAggregate(NamedTuple):
    """One metric over seeds: mean ± sample std, and IQM with its bootstrap CI."""

    n: int
    mean: float
    std: float
    iqm: float
    iqm_ci_low: float
    iqm_ci_high: float


def aggregate_over_seeds(
    values: npt.ArrayLike,
    rng: np.random.Generator,
    n_resamples: int = 2000,
    confidence: float = 0.95,
) -> SeedAggregate:
    """DESIGN §3's report of one metric over seeds: :func:`mean_std`, :func:`iqm` and the
    :func:`bootstrap_ci` of the IQM."""
    arr = _as_values(values)
    mean, std = mean_std(arr)
    low, high = bootstrap_ci(arr, iqm, rng, n_resamples=n_resamples, confidence=confidence)
    return SeedAggregate(
        n=int(arr.size), mean=mean, std=std, iqm=iqm(arr), iqm_ci_low=low, iqm_ci_high=high
    )


# ---------------------------------------------------------------------------------------------
# episodes.csv
# ---------------------------------------------------------------------------------------------


def _format_value(name: str, value: object, row: int) -> str:
    """One cell: ints as ints, floats as ``repr`` (shortest exact round-trip form)."""
    if name in FLOAT_COLUMNS:
        if isinstance(value, numbers.Real | np.bool_):
            return repr(float(value))  # float() first: numpy scalars repr as np.float64(…)
    elif isinstance(value, numbers.Integral | np.bool_):
        return str(int(value))
    elif isinstance(value, numbers.Real) and float(value).is_integer():
        return str(int(float(value)))
    kind = "a real number" if name in FLOAT_COLUMNS else "an integer"
    raise ValueError(f"row {row}: column {name!r} must be {kind}, got {value!r}")


def _format_rows(rows: Sequence[EpisodeRow]) -> list[list[str]]:
    """All rows as CSV cells, validated before anything is written."""
    cells = []
    for i, row in enumerate(rows):
        _check_row(row, i)
        cells.append([_format_value(name, row[name], i) for name in EPISODE_COLUMNS])
    return cells


def _writer(stream: Any) -> Any:
    # "\n" rather than csv's default "\r\n": the same bytes on every platform.
    return csv.writer(stream, lineterminator="\n")


def write_episodes_csv(rows: Sequence[EpisodeRow], path: str | os.PathLike[str]) -> None:
    """Write the episode table to ``path`` atomically (temp file + fsync + ``os.replace``).

    Header = :data:`EPISODE_COLUMNS`; int columns as ints, float columns as ``repr(float)``,
    so the same rows always give the same bytes and :func:`read_episodes_csv` gives them back
    exactly. All rows are validated first; on a ValueError nothing is written.
    """
    cells = _format_rows(rows)
    text = io.StringIO(newline="")
    writer = _writer(text)
    writer.writerow(EPISODE_COLUMNS)
    writer.writerows(cells)
    atomic_write_bytes(Path(path), text.getvalue().encode("utf-8"))


def append_episode_rows(rows: Sequence[EpisodeRow], path: str | os.PathLike[str]) -> None:
    """Append rows to ``path`` in the format of :func:`write_episodes_csv`.

    Writes the header first when the file is new or empty. An existing file must have the
    expected header and end with a complete line (ValueError otherwise, nothing written), so
    appending in chunks gives the same bytes as writing all rows at once.
    """
    target = Path(path)
    cells = _format_rows(rows)
    needs_header = not target.exists() or target.stat().st_size == 0
    if not needs_header:
        with target.open("rb") as stream:
            first_line = stream.readline()
            stream.seek(-1, os.SEEK_END)
            last_byte = stream.read(1)
        header = first_line.decode("utf-8", errors="replace").rstrip("\r\n").split(",")
        _check_header(header, target)
        if last_byte != b"\n":
            raise ValueError(f"{target}: ends in a partial line; refusing to append to it")
    with target.open("a", newline="", encoding="utf-8") as stream:
        writer = _writer(stream)
        if needs_header:
            writer.writerow(EPISODE_COLUMNS)
        writer.writerows(cells)


def _check_header(header: list[str], path: Path) -> None:
    if tuple(header) == EPISODE_COLUMNS:
        return
    names = set(header)
    if len(names) != len(header):
        duplicated = sorted({c for c in header if header.count(c) > 1})
        raise ValueError(f"{path}: header repeats column(s) {duplicated}")
    _check_column_names(names, f"{path}: header")
    raise ValueError(
        f"{path}: header columns are out of order: {header}, expected {list(EPISODE_COLUMNS)}"
    )


def _parse_value(name: str, text: str, line: int, path: Path) -> int | float:
    try:
        return float(text) if name in FLOAT_COLUMNS else int(text)
    except ValueError:
        kind = "a real number" if name in FLOAT_COLUMNS else "an integer"
        raise ValueError(
            f"{path}: line {line}: column {name!r} must be {kind}, got {text!r}"
        ) from None


def read_episodes_csv(path: str | os.PathLike[str]) -> list[dict[str, int | float]]:
    """Read a file written by :func:`write_episodes_csv` / :func:`append_episode_rows`.

    Returns one dict per row (int columns as int, float columns as float). A missing,
    unknown, repeated or misordered header column, a row with the wrong number of fields or a
    cell that does not parse gives a ValueError naming the file, line and column.
    """
    source = Path(path)
    with source.open(newline="", encoding="utf-8") as stream:
        reader = csv.reader(stream)
        header = next(reader, None)
        if header is None:
            raise ValueError(
                f"{source}: file is empty, expected the header {list(EPISODE_COLUMNS)}"
            )
        _check_header(header, source)
        rows: list[dict[str, int | float]] = []
        for fields in reader:
            line = reader.line_num
            if len(fields) != len(EPISODE_COLUMNS):
                expected = len(EPISODE_COLUMNS)
                raise ValueError(
                    f"{source}: line {line} has {len(fields)} fields, expected {expected}"
                )
            rows.append(
                {
                    name: _parse_value(name, text, line, source)
                    for name, text in zip(EPISODE_COLUMNS, fields, strict=True)
                }
            )
    return rows
