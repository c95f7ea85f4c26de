"""One metric of one condition over its seeds, as every table and figure of the report shows it.

Mean ± *sample* std (as the paper reports) and the interquartile mean with a 95 %
percentile-bootstrap CI (:func:`d2cbrl.metrics.aggregate_over_seeds`), from the condition's
rows of the tidy table (:meth:`~d2cbrl.report.conditions.Condition.values`). Every bootstrap of
the report draws from a generator seeded by what it is about (:func:`bootstrap_rng`), so a
cell's CI is the same whatever else the results folder holds, and building twice gives the
same bytes.
"""

from __future__ import annotations

import functools
import zlib

import numpy as np

from d2cbrl import metrics
from d2cbrl.report.conditions import Condition

__all__ = ["BOOTSTRAP_RESAMPLES", "aggregate", "bootstrap_rng"]

#: Resamples per bootstrap CI (rliable's default is 2000 too).
BOOTSTRAP_RESAMPLES = 2000
_BOOTSTRAP_SEED = 20_240_611  # arbitrary, fixed: the report is deterministic


def bootstrap_rng(metric_id: str, condition_uid: str) -> np.random.Generator:
    """The generator of one cell's bootstrap: seeded by the metric and the condition only."""
    digest = zlib.crc32(f"{metric_id}\n{condition_uid}".encode())
    return np.random.default_rng([_BOOTSTRAP_SEED, digest])


def aggregate(condition: Condition, metric: str) -> metrics.SeedAggregate | None:
    """``metric`` over the condition's seeds (in seed order); None if no seed has a value."""
    values = condition.values(metric)
    if not values:
        return None
    return _aggregate(metric, condition.uid, values)


@functools.lru_cache(maxsize=4096)
def _aggregate(metric_id: str, uid: str, values: tuple[float, ...]) -> metrics.SeedAggregate:
    # Cached: the tables, the claims and the figures ask for the same cells, and a bootstrap
    # of 2000 resamples is the report's main cost. The arguments determine the result.
    rng = bootstrap_rng(metric_id, uid)
    return metrics.aggregate_over_seeds(values, rng, n_resamples=BOOTSTRAP_RESAMPLES)
