"""Statistics over seeds and across settings (rliable's; Agarwal et al. 2021).

:func:`mean_std` (the paper's "±"), :func:`iqm` and :func:`bootstrap_ci` (the interquartile
mean, ``scipy.stats.trim_mean``, with a percentile-bootstrap CI, ``scipy.stats.bootstrap``),
:func:`aggregate_over_seeds` (all of them for one metric); between two conditions
:func:`probability_of_improvement` P(X > Y) with its CI, and its average over settings; across
settings (Fig. 6's (N, G) cells) :func:`sign_test` and :func:`rank_trend` (Spearman's ρ).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from scipy import stats

from d2cbrl.metrics._checks import _check_real, _check_window

__all__ = [
    "SeedAggregate",
    "SignTest",
    "Trend",
    "aggregate_over_seeds",
    "average_probability_of_improvement",
    "average_probability_of_improvement_ci",
    "bootstrap_ci",
    "iqm",
    "mean_std",
    "paired_bootstrap_ci",
    "probability_of_improvement",
    "probability_of_improvement_ci",
    "rank_trend",
    "sign_test",
    "trim_mean",
]

FloatArray = npt.NDArray[np.float64]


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
    """``scipy.stats.trim_mean``: sort, drop ``int(proportion_to_cut × n)`` values from each
    end, average the rest."""
    arr = _as_values(values)
    p = _check_real(proportion_to_cut, "proportion_to_cut")
    if not 0.0 <= p < 0.5:
        raise ValueError(f"proportion_to_cut must be in [0, 0.5), got {proportion_to_cut!r}")
    return float(stats.trim_mean(arr, p))


def iqm(values: npt.ArrayLike) -> float:
    """Interquartile mean as in rliable: ``trim_mean(values, 0.25)`` (middle 50 %)."""
    return trim_mean(values, 0.25)


def _iqm_along(resamples: FloatArray, axis: int = -1) -> FloatArray:
    """:func:`iqm` of every resample at once (the bootstrap's vectorised statistic: one
    ``scipy.stats.trim_mean`` call instead of one per resample, the same numbers)."""
    return np.asarray(stats.trim_mean(resamples, 0.25, axis=axis))


def bootstrap_ci(
    values: npt.ArrayLike,
    statistic: Callable[..., float | FloatArray],
    rng: np.random.Generator,
    n_resamples: int = 2000,
    confidence: float = 0.95,
    vectorized: bool = False,
) -> tuple[float, float]:
    """Percentile-bootstrap confidence interval of ``statistic`` over ``values``.

    ``vectorized``: ``statistic(resamples, axis=-1)`` computes every resample's value at once
    (scipy's ``vectorized=True``; same resamples, same numbers, far faster).

    ``scipy.stats.bootstrap(method="percentile")``: ``n_resamples`` resamples of len(values)
    with replacement drawn from ``rng``, and the (1 − confidence)/2 and (1 + confidence)/2
    quantiles (linear interpolation) of the statistic over them.
    """
    arr = _as_values(values)
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    _check_window(n_resamples, "n_resamples")
    if not 0.0 < _check_real(confidence, "confidence") < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if arr.size == 1:  # every resample is the one value (scipy refuses a single sample)
        value = float(statistic(arr))
        return value, value
    result = stats.bootstrap(
        (arr,),
        statistic,
        n_resamples=n_resamples,
        confidence_level=confidence,
        method="percentile",
        vectorized=vectorized,
        rng=rng,
    )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def paired_bootstrap_ci(
    a: npt.ArrayLike,
    b: npt.ArrayLike,
    statistic: Callable[..., float | FloatArray],
    rng: np.random.Generator,
    n_resamples: int = 2000,
    confidence: float = 0.95,
    vectorized: bool = False,
) -> tuple[float, float]:
    """Percentile-bootstrap CI of ``statistic(a, b)`` over paired samples: ``a[i]`` and
    ``b[i]`` are one seed's values of two settings (the same layouts), and a resample draws
    seeds, keeping each pair together (``scipy.stats.bootstrap(paired=True)``).

    ``vectorized``: ``statistic(a_resamples, b_resamples, axis=-1)`` computes every
    resample's value at once (as in :func:`bootstrap_ci`: same resamples, same numbers)."""
    x, y = _as_values(a), _as_values(b)
    if x.size != y.size:
        raise ValueError(f"paired samples must have one length, got {x.size} and {y.size}")
    if x.size == 1:
        value = float(statistic(x, y))
        return value, value
    result = stats.bootstrap(
        (x, y),
        statistic,
        n_resamples=n_resamples,
        confidence_level=confidence,
        method="percentile",
        paired=True,
        vectorized=vectorized,
        rng=rng,
    )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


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
    """The report of one metric over seeds (docs/design.md#statistics): :func:`mean_std`,
    :func:`iqm` and the :func:`bootstrap_ci` of the IQM."""
    arr = _as_values(values)
    mean, std = mean_std(arr)
    low, high = bootstrap_ci(
        arr, _iqm_along, rng, n_resamples=n_resamples, confidence=confidence, vectorized=True
    )
    return SeedAggregate(
        n=int(arr.size), mean=mean, std=std, iqm=iqm(arr), iqm_ci_low=low, iqm_ci_high=high
    )


def probability_of_improvement(x: npt.ArrayLike, y: npt.ArrayLike) -> float:
    """P(X > Y) over seeds, as rliable: the share of the ``len(x) · len(y)`` pairs of one run
    of X and one of Y where X's value is higher, a tie counting one half (the Mann–Whitney U
    statistic over ``len(x) · len(y)``). 1: X beats Y on every pair; 0.5: no difference."""
    a, b = _as_values(x, "x"), _as_values(y, "y")
    greater = a[:, None] > b[None, :]
    ties = a[:, None] == b[None, :]
    return float(np.mean(greater + 0.5 * ties))


def probability_of_improvement_ci(
    x: npt.ArrayLike,
    y: npt.ArrayLike,
    rng: np.random.Generator,
    n_resamples: int = 2000,
    confidence: float = 0.95,
) -> tuple[float, float]:
    """Percentile-bootstrap CI of :func:`probability_of_improvement`: each resample draws
    ``len(x)`` runs of X and ``len(y)`` runs of Y with replacement, independently (rliable's
    stratified bootstrap, one task), from ``rng``; then the (1 ∓ confidence)/2 quantiles."""
    return average_probability_of_improvement_ci([(x, y)], rng, n_resamples, confidence)


def average_probability_of_improvement(
    tasks: Sequence[tuple[npt.ArrayLike, npt.ArrayLike]],
) -> float:
    """rliable's average probability of improvement over tasks: the mean over ``tasks`` — one
    ``(x, y)`` pair of per-seed values each, e.g. one per setting — of
    :func:`probability_of_improvement` ``(x, y)``."""
    if not tasks:
        raise ValueError("tasks must hold at least one (x, y) pair")
    return float(np.mean([probability_of_improvement(x, y) for x, y in tasks]))


def average_probability_of_improvement_ci(
    tasks: Sequence[tuple[npt.ArrayLike, npt.ArrayLike]],
    rng: np.random.Generator,
    n_resamples: int = 2000,
    confidence: float = 0.95,
) -> tuple[float, float]:
    """Percentile-bootstrap CI of :func:`average_probability_of_improvement`, stratified as
    rliable's: each resample draws, task by task in order, ``len(x)`` runs of X then ``len(y)``
    runs of Y with replacement from ``rng``, and averages the tasks' P(X > Y); then the
    (1 ∓ confidence)/2 quantiles. With one task it is :func:`probability_of_improvement_ci`."""
    if not tasks:
        raise ValueError("tasks must hold at least one (x, y) pair")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    _check_window(n_resamples, "n_resamples")
    if not 0.0 < _check_real(confidence, "confidence") < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    estimates = np.zeros(n_resamples)
    for x, y in tasks:
        a, b = _as_values(x, "x"), _as_values(y, "y")
        xs = a[rng.integers(0, a.size, size=(n_resamples, a.size))]  # (R, n_x)
        ys = b[rng.integers(0, b.size, size=(n_resamples, b.size))]  # (R, n_y)
        pairs = (xs[:, :, None] > ys[:, None, :]) + 0.5 * (xs[:, :, None] == ys[:, None, :])
        estimates += pairs.mean(axis=(1, 2))  # (R,)
    estimates /= len(tasks)
    low, high = np.quantile(estimates, [(1 - confidence) / 2, (1 + confidence) / 2])
    return float(low), float(high)


class SignTest(NamedTuple):
    """:func:`sign_test`'s result."""

    positive: int  # differences > 0
    compared: int  # differences ≠ 0
    p_greater: float  # one-sided p: "positive more often than negative"
    p_less: float  # one-sided p: "negative more often than positive"


def sign_test(differences: npt.ArrayLike) -> SignTest:
    """The exact sign test of paired differences (one per setting, e.g. sharing − no sharing
    per (N, G) cell): zeros are dropped, and the count of positive ones among the rest is
    tested against Binomial(compared, 1/2) (``scipy.stats.binomtest``), one-sided each way.
    No nonzero difference: both p-values are 1."""
    arr = _as_values(differences, "differences")
    positive, compared = int(np.sum(arr > 0)), int(np.sum(arr != 0))
    if compared == 0:
        return SignTest(0, 0, 1.0, 1.0)
    return SignTest(
        positive,
        compared,
        float(stats.binomtest(positive, compared, 0.5, alternative="greater").pvalue),
        float(stats.binomtest(positive, compared, 0.5, alternative="less").pvalue),
    )


class Trend(NamedTuple):
    """:func:`rank_trend`'s result."""

    rho: float  # Spearman's ρ; nan when x or y is constant
    p_increasing: float  # one-sided p of ρ > 0 (nan with rho)
    p_decreasing: float  # one-sided p of ρ < 0
    n: int  # pairs


def rank_trend(x: npt.ArrayLike, y: npt.ArrayLike) -> Trend:
    """Whether ``y`` grows with ``x`` (e.g. the gain of sharing with the team size N):
    Spearman's rank correlation (``scipy.stats.spearmanr``; ties get their average rank) and
    its one-sided p-values (scipy's t approximation). Needs ≥ 3 pairs."""
    a, b = _as_values(x, "x"), _as_values(y, "y")
    if a.size != b.size:
        raise ValueError(f"x and y must have one length, got {a.size} and {b.size}")
    if a.size < 3:
        raise ValueError(f"a rank trend needs at least 3 pairs, got {a.size}")
    if np.all(a == a[0]) or np.all(b == b[0]):
        return Trend(math.nan, math.nan, math.nan, int(a.size))
    up = stats.spearmanr(a, b, alternative="greater")
    down = stats.spearmanr(a, b, alternative="less")
    return Trend(float(up.statistic), float(up.pvalue), float(down.pvalue), int(a.size))
