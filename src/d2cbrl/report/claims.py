"""The claims engine: a declared :class:`~d2cbrl.catalog.page.ClaimSpec` → one
:class:`ClaimRow`, with one verdict rule (:func:`verdict`), for every claim of the report.

A claim over seeds (Tables I / II, Fig. 5) compares two conditions on the seeds both hold —
they meet the same layouts — with a paired percentile-bootstrap CI of its statistic
(:func:`d2cbrl.metrics.paired_bootstrap_ci`). A claim across cells (Fig. 6) takes one gain per
cell (ours − baseline, over the seeds both hold) and tests them together: their mean (a
bootstrap CI over cells), the cells with a positive gain (:func:`d2cbrl.metrics.sign_test`),
or their rank trend along a field (:func:`d2cbrl.metrics.rank_trend`). Either way the
evidence is an :class:`Evidence` and the verdict the same rule.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from d2cbrl import metrics
from d2cbrl.catalog.page import MIN_FOR_VERDICT, ClaimSpec, ClaimsTable
from d2cbrl.report.cells import DASH, num
from d2cbrl.report.conditions import Condition, find, matches, paired
from d2cbrl.report.stats import BOOTSTRAP_RESAMPLES, bootstrap_rng
from d2cbrl.report.table import Table

__all__ = ["ALPHA", "ClaimRow", "Evidence", "claims_table", "evaluate", "verdict"]

#: One-sided tests of claims across cells hold at p below this.
ALPHA = 0.05

# What "no effect" is for each statistic; None: the claim is a value, not a comparison.
_NULL: dict[str, float | None] = {
    "reduction": 0.0,
    "difference": 0.0,
    "ratio": 1.0,
    "value": None,
    "mean": 0.0,
    "positive": None,
    "spearman_rho": None,
}


class Evidence(NamedTuple):
    """What a verdict rests on: ``n`` seeds (paired) or cells (``over``), and a 95 % CI of the
    claim's statistic (``low``, ``high``) or one-sided p-values for the claimed direction and
    the opposite one; ``missing``: why there is none though ``n`` would do."""

    n: int
    over: str  # "seeds" or "cells"
    low: float | None = None
    high: float | None = None
    p_claimed: float | None = None
    p_opposite: float | None = None
    missing: str = ""


def verdict(
    evidence: Evidence, *, claimed: float | None, null: float | None, direction: float = 1.0
) -> str:
    """Whether a claim holds, at 95 % confidence.

    With fewer than :data:`~d2cbrl.catalog.page.MIN_FOR_VERDICT` seeds or cells there is no
    verdict (with two seeds a percentile bootstrap is little more than their range). A test
    holds at p < :data:`ALPHA` on the claimed side (the opposite holds at p < ALPHA on the
    other). A CI: a comparison (``null``: its no-effect value) holds when the CI lies on the
    claimed side of ``null`` — the side of ``claimed``, the paper's number, or where the paper
    gives words only, above for ``direction`` > 0 and below for < 0 — and the verdict then
    says whether the paper's value itself lies in the CI; a value claim (``null`` None) holds
    when the paper's value lies in the CI.
    """
    too_few = f"n/a (< {MIN_FOR_VERDICT} {evidence.over})"
    if evidence.n < MIN_FOR_VERDICT:
        return too_few
    if evidence.missing:
        return f"n/a ({evidence.missing})"
    if evidence.p_claimed is not None and evidence.p_opposite is not None:
        if evidence.p_claimed < ALPHA:
            return "yes"
        if evidence.p_opposite < ALPHA:
            return "no: the opposite holds"
        return f"not shown (p ≥ {ALPHA:g})"
    low, high = evidence.low, evidence.high
    if low is None or high is None:
        return too_few
    inside = claimed is not None and low <= claimed <= high
    if null is None:
        return "yes (paper's value in CI)" if inside else "no (paper's value outside CI)"
    if claimed is None:
        side = 1.0 if direction > 0 else -1.0
    else:
        side = 1.0 if claimed >= null else -1.0
    near, far = (low, high) if side > 0 else (high, low)  # the CI's ends nearer / farther
    if side * (near - null) > 0:  # the whole CI on the claimed side
        if claimed is None:
            return "yes"
        return "yes (paper's value in CI)" if inside else "direction only"
    if side * (far - null) < 0:  # the whole CI on the other side
        return "no: the opposite holds"
    return "not shown (CI includes no effect)"


class ClaimRow(NamedTuple):
    """One claim against our runs: the paper's text and the number derived from its tables,
    ours (the claim's statistic), its CI or p-value, what the evidence is over, the verdict."""

    claim: str
    unit: str
    statistic: str
    paper_text: float | str | None
    paper_derived: float | None
    ours: float | int | None
    ci_low: float | None
    ci_high: float | None
    p_value: float | None
    n: int  # seeds (paired) or cells the evidence is over
    over: str  # "seeds" or "cells"
    holds: str

    @classmethod
    def of(
        cls, spec: ClaimSpec, ours: float | int | None, evidence: Evidence, holds: str
    ) -> ClaimRow:
        """The row of ``spec``: the paper's side from the spec; n, over, the CI and the
        claimed direction's p-value from the ``evidence`` the verdict rested on."""
        return cls(
            claim=spec.text,
            unit=spec.unit,
            statistic=spec.statistic,
            paper_text=spec.paper_text,
            paper_derived=spec.paper_derived,
            ours=ours,
            ci_low=evidence.low,
            ci_high=evidence.high,
            p_value=evidence.p_claimed,
            n=evidence.n,
            over=evidence.over,
            holds=holds,
        )


def _paired_statistic(kind: str) -> Callable[..., Any]:
    """A claim's number from two conditions' per-seed values ``x`` (baseline) and ``y``
    (ours): ``statistic(x, y, axis=-1)``, the mean over the last axis, so that one call takes
    every bootstrap resample (vectorised) and a 1-D call gives the claim's own number."""
    if kind == "reduction":
        return lambda x, y, axis=-1: (
            100.0 * (np.mean(x, axis=axis) - np.mean(y, axis=axis)) / np.mean(x, axis=axis)
        )
    if kind == "difference":
        return lambda x, y, axis=-1: np.mean(y, axis=axis) - np.mean(x, axis=axis)
    if kind == "ratio":
        return lambda x, y, axis=-1: np.mean(x, axis=axis) / np.mean(y, axis=axis)
    return lambda x, y, axis=-1: np.mean(y, axis=axis)  # "value": y alone


def _of_means(
    kind: str, baseline: Condition | None, ours: Condition | None, metric: str
) -> float | None:
    """The claim's number from each condition's mean over all its seeds (when no seed is
    paired); None where a condition or its values are missing, or it would divide by 0."""
    y = None if ours is None or not ours.values(metric) else float(np.mean(ours.values(metric)))
    if kind == "value":
        return y
    x = None
    if baseline is not None and baseline.values(metric):
        x = float(np.mean(baseline.values(metric)))
    if x is None or y is None:
        return None
    if kind == "reduction":
        return None if x == 0 else 100.0 * (x - y) / x
    if kind == "ratio":
        return None if y == 0 else x / y
    return y - x  # "difference"


def _over_seeds(spec: ClaimSpec, conditions: Sequence[Condition]) -> ClaimRow:
    """A claim over the seeds both conditions hold (ours is its statistic over those seeds, so
    it lies in its CI while some condition misses seeds; over each one's own seeds when none
    is paired)."""
    ours_c, base_c = find(conditions, spec.ours), find(conditions, spec.baseline)
    seeds, x, y = paired(ours_c if spec.statistic == "value" else base_c, ours_c, spec.metric)
    statistic = _paired_statistic(spec.statistic)
    low = high = None
    ours: float | None = None
    divides_by_zero = (
        spec.statistic in ("reduction", "ratio")
        and bool(seeds)
        and (np.mean(x if spec.statistic == "reduction" else y) == 0)
    )
    if seeds and not divides_by_zero:
        key = spec.bootstrap_key or f"claim:{spec.text}:{spec.metric}"
        rng = bootstrap_rng(key, "" if ours_c is None else ours_c.uid)
        low, high = metrics.paired_bootstrap_ci(
            x, y, statistic, rng, BOOTSTRAP_RESAMPLES, vectorized=True
        )
        ours = float(statistic(x, y))
    else:
        ours = _of_means(spec.statistic, base_c, ours_c, spec.metric)
    claimed = spec.paper_text if isinstance(spec.paper_text, float | int) else spec.paper_derived
    evidence = Evidence(len(seeds), "seeds", low, high)
    holds = verdict(
        evidence,
        claimed=None if claimed is None else float(claimed),
        null=_NULL[spec.statistic],
        direction=spec.direction,
    )
    return ClaimRow.of(spec, ours, evidence, holds)


def cell_gains(
    spec: ClaimSpec, conditions: Sequence[Condition]
) -> list[tuple[tuple[object, ...], float]]:
    """(cell, gain) per cell where both ``spec.ours`` and ``spec.baseline`` have runs (the
    first condition of each in a cell), in cell order: the mean over the seeds both hold of
    ours − baseline."""
    assert spec.baseline is not None  # a cell claim compares (ClaimSpec checks it)
    sides: dict[tuple[object, ...], dict[bool, Condition]] = {}
    for c in conditions:
        for is_ours, match in ((True, spec.ours), (False, spec.baseline)):
            if matches(c, match):
                key = tuple(c.value(f) for f in spec.cells)
                sides.setdefault(key, {}).setdefault(is_ours, c)
    gains = []
    for key in sorted(sides):
        on, off = sides[key].get(True), sides[key].get(False)
        seeds, x, y = paired(off, on, spec.metric)
        if seeds:
            gains.append((key, float(np.mean(y - x))))
    return gains


def _across_cells(spec: ClaimSpec, conditions: Sequence[Condition]) -> ClaimRow | None:
    """A claim across cells; None when no cell has both conditions."""
    gains = cell_gains(spec, conditions)
    if not gains:
        return None
    values = np.array([gain for _, gain in gains])
    n = len(gains)
    ours: float | int | None = None
    evidence = Evidence(n, "cells")
    if spec.statistic == "mean":
        rng = bootstrap_rng(spec.bootstrap_key or f"claim:{spec.text}:{spec.metric}", "")
        low, high = metrics.bootstrap_ci(values, np.mean, rng, BOOTSTRAP_RESAMPLES, vectorized=True)
        ours = float(values.mean())
        evidence = Evidence(n, "cells", low, high)
    elif spec.statistic == "positive":
        sign = metrics.sign_test(values)
        ours = sign.positive
        evidence = Evidence(n, "cells", p_claimed=sign.p_greater, p_opposite=sign.p_less)
    else:  # "spearman_rho"
        along = np.array([key[spec.cells.index(spec.along)] for key, _ in gains], dtype=float)
        if len(set(along)) < MIN_FOR_VERDICT:
            evidence = Evidence(
                n, "cells", missing=f"< {MIN_FOR_VERDICT} values of {spec.along_name}"
            )
        else:
            trend = metrics.rank_trend(along, values)
            if math.isnan(trend.rho):
                evidence = Evidence(n, "cells", missing="no variation")
            else:
                ours = trend.rho
                evidence = Evidence(
                    n, "cells", p_claimed=trend.p_increasing, p_opposite=trend.p_decreasing
                )
    holds = verdict(evidence, claimed=None, null=_NULL[spec.statistic], direction=spec.direction)
    return ClaimRow.of(spec, ours, evidence, holds)


def evaluate(spec: ClaimSpec, conditions: Sequence[Condition]) -> ClaimRow | None:
    """The row of one declared claim against ``conditions``; None for a claim across cells
    when no cell holds both of its conditions."""
    if spec.across_cells:
        return _across_cells(spec, conditions)
    return _over_seeds(spec, conditions)


# -- the claims tables -------------------------------------------------------------------------

_UNIT_SUFFIX = {"%": " %", "pp": " pp", "×": "×", "reward": "", "episodes": " ep", "steps": ""}


def _claim_text(value: float | str | None, unit: str, digits: int | None = 2) -> str:
    """A claim's number with its unit; ``digits=None``: as the paper prints it (``:g``)."""
    if value is None:
        return DASH
    if isinstance(value, str):
        return value
    sign = "+" if unit in ("pp", "reward", "episodes", "steps") and value > 0 else ""
    number = f"{value:g}" if digits is None else num(value, digits)
    return f"{sign}{number}{_UNIT_SUFFIX[unit]}"


def _ci_text(row: ClaimRow) -> str:
    if row.ci_low is None or row.ci_high is None or row.n < 2:
        return DASH
    low, high = _claim_text(row.ci_low, row.unit), _claim_text(row.ci_high, row.unit)
    return f"[{low}, {high}] ({row.n} {row.over})"


_SEEDS_NOTE = (
    "Ours: from the means over the seeds both settings hold (those of the table "
    "above once every setting has all its seeds). CI: percentile bootstrap over "
    "seeds, paired (a resample keeps each seed's runs of both settings together: they "
    "meet the same layouts). Holds?: a comparison holds when its CI lies on the "
    "claimed side of no effect (then: is the paper's value in our CI?); a value claim "
    f"when the paper's value lies in our CI; a verdict needs ≥ {MIN_FOR_VERDICT} "
    "paired seeds."
)


def _seeds_table(entry: ClaimsTable, rows: Sequence[ClaimRow]) -> Table:
    return Table(
        name=entry.name,
        title=entry.title,
        header=(
            "Claim",
            entry.paper_header,
            entry.derived_header,
            "Ours",
            "Ours, 95 % CI",
            "Holds?",
        ),
        align="lrrrrl",
        rows=tuple(
            (
                r.claim,
                _claim_text(r.paper_text, r.unit, None),
                _claim_text(r.paper_derived, r.unit),
                _claim_text(r.ours, r.unit),
                _ci_text(r),
                r.holds or DASH,
            )
            for r in rows
        ),
        data_header=(
            "claim",
            "unit",
            "paper_text",
            "paper_derived",
            "ours",
            "ci_low",
            "ci_high",
            "n_seeds",
            "holds",
        ),
        data=tuple(
            (
                r.claim,
                r.unit,
                r.paper_text,
                r.paper_derived,
                r.ours,
                r.ci_low,
                r.ci_high,
                r.n,
                r.holds,
            )
            for r in rows
        ),
        notes=(_SEEDS_NOTE, *entry.notes),
    )


def _cell_texts(row: ClaimRow) -> tuple[str, str]:
    """(ours, its CI or test) of a claim across cells, as its table shows them."""
    if row.statistic == "mean":
        return _claim_text(row.ours, row.unit), _ci_text(row)
    if row.statistic == "positive":
        return f"{row.ours} of {row.n}", f"sign test p = {row.p_value:.3g}"
    if row.ours is None:
        return DASH, DASH
    return f"ρ = {row.ours:+.2f}", f"Spearman p = {row.p_value:.3g}"


def _cells_table(entry: ClaimsTable, rows: Sequence[ClaimRow]) -> Table:
    texts = [_cell_texts(r) for r in rows]
    return Table(
        name=entry.name,
        title=entry.title,
        header=("Claim", entry.paper_header, "Ours", "95 % CI / test", "Holds?"),
        align="lllll",
        rows=tuple(
            (r.claim, str(r.paper_text), ours, test, r.holds)
            for r, (ours, test) in zip(rows, texts, strict=True)
        ),
        data_header=(
            *("claim", "unit", "paper_text", "statistic", "ours"),
            *("ci_low", "ci_high", "p_value", "n_cells", "holds"),
        ),
        data=tuple(
            (
                r.claim,
                r.unit,
                r.paper_text,
                r.statistic,
                r.ours,
                r.ci_low,
                r.ci_high,
                r.p_value,
                r.n,
                r.holds,
            )
            for r in rows
        ),
        notes=entry.notes,
    )


def claims_table(entry: ClaimsTable, conditions: Sequence[Condition]) -> Table:
    """The declared claims of ``entry`` against ``conditions``, one row each (a claim across
    cells with no cell left out), with our CI or test and the verdict."""
    rows = [row for spec in entry.claims if (row := evaluate(spec, conditions)) is not None]
    across = bool(entry.claims) and entry.claims[0].across_cells
    return (_cells_table if across else _seeds_table)(entry, rows)
