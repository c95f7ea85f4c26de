"""What becomes of the cases an agent receives, and which failures no case took part in (beyond
the paper; docs/design.md#metrics).

From the episode table's ``cases_received``, ``received_added``, ``received_replaced``,
``n_case_received``, ``received_cases_held``, ``own_cases_trust`` and ``received_cases_trust``
(:mod:`d2cbrl.episodes`), one run's :class:`ReceivedCases`:

===========================  ==================================================================
field                        definition (one run, over its agent-episodes)
===========================  ==================================================================
``received``                 mean cases delivered to an agent per episode
``added_share``              of the delivered cases, those Retain added as a new problem
``replaced_share``           of the delivered cases, those that replaced the stored case of
                             their problem (the rest were not stored)
``step_share``               of the steps whose action came from a case, those on a case
                             another agent produced
``received_trust``           mean trust of the received cases an agent holds, over the
                             agent-episodes that hold any
``own_trust``                the same for the cases the agent produced itself
===========================  ==================================================================

A share without a denominator (nothing delivered, no case step, nothing held) is None, and so
is every field of a table written before these columns existed (:func:`received_cases`).

:func:`case_free`: the agent-episodes with no step on a case's action — their share, their
success rate (what the DQN and exploration achieve alone) and their share of the failures
(failures the case memory took no part in); from the first schema's ``success`` and
``n_case``, so every run has it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from d2cbrl.episodes import check_table
from d2cbrl.metrics.per_run import Table

__all__ = ["RECEIVED_COLUMNS", "CaseFree", "ReceivedCases", "case_free", "received_cases"]

#: The episode-table columns :func:`received_cases` needs (one addition of the schema).
RECEIVED_COLUMNS: tuple[str, ...] = (
    "cases_received",
    "received_added",
    "received_replaced",
    "own_cases_trust",
    "received_cases_trust",
)


class ReceivedCases(NamedTuple):
    """One run's received cases (see the module doc); None where a share has no denominator."""

    received: float
    added_share: float | None
    replaced_share: float | None
    step_share: float | None
    received_trust: float | None
    own_trust: float | None


def _share(part: float, whole: float) -> float | None:
    return part / whole if whole > 0 else None


def _mean_where(values: np.ndarray, where: np.ndarray) -> float | None:
    return float(values[where].mean()) if where.any() else None


def received_cases(table: Table) -> ReceivedCases | None:
    """:class:`ReceivedCases` of ``table``, or None for a table without the received-case
    columns (written before they existed)."""
    a = check_table(table)
    if not all(a.has(c) for c in (*RECEIVED_COLUMNS, "n_case_received", "received_cases_held")):
        return None
    delivered = float(a["cases_received"].sum())
    received_held = a["received_cases_held"]
    own_held = a["case_base_size"] - received_held
    return ReceivedCases(
        received=float(a["cases_received"].mean()),
        added_share=_share(float(a["received_added"].sum()), delivered),
        replaced_share=_share(float(a["received_replaced"].sum()), delivered),
        step_share=_share(float(a["n_case_received"].sum()), float(a["n_case"].sum())),
        received_trust=_mean_where(a["received_cases_trust"], received_held > 0),
        own_trust=_mean_where(a["own_cases_trust"], own_held > 0),
    )


class CaseFree(NamedTuple):
    """One run's agent-episodes with no case step: their ``share`` of all agent-episodes,
    their ``success`` rate (None: there are none) and their share of the failed agent-episodes
    (``of_failures``; None: none failed)."""

    share: float
    success: float | None
    of_failures: float | None


def case_free(table: Table) -> CaseFree:
    """:class:`CaseFree` of ``table``."""
    a = check_table(table)
    free, failed = a["n_case"] == 0, a["success"] == 0
    n_free, n_failed = np.count_nonzero(free), np.count_nonzero(failed)
    return CaseFree(
        share=n_free / len(free),
        success=float(np.count_nonzero(free & ~failed) / n_free) if n_free else None,
        of_failures=float(np.count_nonzero(free & failed) / n_failed) if n_failed else None,
    )
