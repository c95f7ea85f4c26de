"""What the report measures per run: the metrics of its tables, figures and claims.

A :class:`Metric` turns one finished run (its ``summary.json``, its episode table, its config)
into one number; :data:`METRICS` holds them by id. :func:`measure_run` computes every metric of
a run once — the rows of the report's one tidy table (condition, seed, metric, value) that
:mod:`.conditions` builds when it reads a results folder, and that every table, figure and
claim reads (:meth:`~d2cbrl.report.conditions.Condition.values`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from d2cbrl import metrics
from d2cbrl.cbr import case_bytes, problem_bytes
from d2cbrl.config import CASE_LEARNERS
from d2cbrl.env.factory import view_channels
from d2cbrl.results import RunFolder as Run

__all__ = [
    "ADAPTATION_METRICS",
    "IMPROVEMENT_METRICS",
    "METRICS",
    "TRANSITION_FIELD_BYTES",
    "Metric",
    "measure_run",
]


class Metric(NamedTuple):
    """One per-run number that the tables aggregate over seeds."""

    id: str  # summary.json key (or a name for a derived one)
    label: str
    unit: str
    digits: int  # decimals of the mean; the std gets one fewer, as in the paper's tables
    per_run: Callable[[Run], float | None]


def _from_summary(key: str, scale: float = 1.0) -> Callable[[Run], float | None]:
    def value(run: Run) -> float | None:
        raw = run.value(key)
        return None if raw is None else raw * scale

    return value


def _episode_length(run: Run) -> float | None:
    return metrics.average_episode_length(run.table)


# From the episode table, not summary.json: runs finished before these keys existed report too.
def _zero_shot(run: Run) -> float | None:
    value = metrics.average_adaptation_after_shift(run.table).zero_shot
    return None if value is None else 100.0 * value


def _auc20(run: Run) -> float | None:
    value = metrics.average_adaptation_after_shift(run.table).auc20
    return None if value is None else 100.0 * value


def _post_shift_collisions(run: Run) -> float | None:
    return metrics.average_post_shift_anatomy(run.table).collisions


def _post_shift_case_share(run: Run) -> float | None:
    value = metrics.average_post_shift_anatomy(run.table).case_collision_share
    return None if value is None else 100.0 * value


def _benchmark(field: str, scale: float = 1.0) -> Callable[[Run], float | None]:
    """A POGEMA benchmark metric of the run (:func:`d2cbrl.metrics.average_benchmark`)."""

    def value(run: Run) -> float | None:
        return getattr(metrics.average_benchmark(run.table), field) * scale

    return value


def _conflicts(run: Run) -> float | None:
    return metrics.conflicts_per_agent_episode(run.table)


def _case_free(field: str) -> Callable[[Run], float | None]:
    """A field of the run's :func:`d2cbrl.metrics.case_free`, in percent (None for a learner
    without a case memory)."""

    def value(run: Run) -> float | None:
        if run.config.algo not in CASE_LEARNERS:
            return None
        raw = getattr(metrics.case_free(run.table), field)
        return None if raw is None else 100.0 * raw

    return value


def _received(field: str, scale: float = 1.0) -> Callable[[Run], float | None]:
    """A field of the run's :func:`d2cbrl.metrics.received_cases` (None for a learner without
    a case memory, or a run written before the received-case columns)."""

    def value(run: Run) -> float | None:
        if run.config.algo not in CASE_LEARNERS:
            return None
        summary = metrics.received_cases(run.table)
        raw = None if summary is None else getattr(summary, field)
        return None if raw is None else raw * scale

    return value


def _case_kib(run: Run) -> float:
    """KiB of one case of this run (:func:`d2cbrl.cbr.case_bytes`, with its environment's view
    channels)."""
    env = run.config.env
    return case_bytes(view_channels(env), env.view_size, env.global_coords) / 1024


def _stored_kib(key: str) -> Callable[[Run], float | None]:
    def value(run: Run) -> float | None:
        cases = run.value(key)
        return None if cases is None else cases * _case_kib(run)

    return value


#: Bytes of a broadcast transition besides its two views: action, reward, terminated,
#: from_case and steps_to_go, at 8 bytes each (the convention of a case's fields).
TRANSITION_FIELD_BYTES = 5 * 8


def _transition_kib(run: Run) -> float:
    """KiB of one transition shared replay broadcasts: the view before and after the step
    (with their positions under global coordinates) plus :data:`TRANSITION_FIELD_BYTES`."""
    env = run.config.env
    problem = problem_bytes(view_channels(env), env.view_size, env.global_coords)
    return (2 * problem + TRANSITION_FIELD_BYTES) / 1024


def _sent_kib_bound(run: Run) -> float | None:
    """Upper bound of the KiB the team broadcasts per episode, from the episode
    table: each broadcast carries the sender's loop-erased trajectory, at most its episode
    length in cases (and at most the channel's case budget); shared replay's carries the
    sender's episode as transitions, exactly that many."""
    table, budget = run.table, run.config.channel.case_budget
    items = table["length"] if budget is None else np.minimum(table["length"], budget)
    n_episodes = len(np.unique(table["episode"]))
    size = _transition_kib(run) if run.config.algo == "shared_replay" else _case_kib(run)
    return float((table["messages_sent"] * items).sum()) * size / n_episodes


#: The metrics of the tables, by id. Success rate is in percent, as the paper prints it.
METRICS: dict[str, Metric] = {
    m.id: m
    for m in (
        Metric("average_reward", "Avg Reward", "reward", 2, _from_summary("average_reward")),
        Metric(
            "average_steps_to_convergence",
            "Avg Steps to Convergence",
            "steps",
            2,
            _from_summary("average_steps_to_convergence"),
        ),
        Metric("average_episode_length", "Avg Episode Length", "steps", 2, _episode_length),
        Metric("success_rate", "Success Rate (%)", "%", 2, _from_summary("success_rate", 100.0)),
        Metric(
            "recovery_after_shift",
            "Recovery after Shift (episodes)",
            "episodes",
            1,
            _from_summary("recovery_after_shift"),
        ),
        Metric(
            "stored_cases", "Stored Cases (per agent)", "cases", 1, _from_summary("stored_cases")
        ),
        Metric(
            "stored_cases_team",
            "Stored Cases (team)",
            "cases",
            1,
            _from_summary("stored_cases_team"),
        ),
        Metric("stored_kib", "Stored KiB (per agent)", "KiB", 1, _stored_kib("stored_cases")),
        Metric("stored_kib_team", "Stored KiB (team)", "KiB", 1, _stored_kib("stored_cases_team")),
        Metric("sent_kib_bound", "Sent KiB / episode (≤)", "KiB", 2, _sent_kib_bound),
        Metric(
            "zero_shot_success_after_shift",
            "Zero-shot Success after Shift (%)",
            "%",
            1,
            _zero_shot,
        ),
        Metric("success_auc20_after_shift", "AUC20 Success after Shift (%)", "%", 1, _auc20),
        Metric(
            "post_shift_collisions",
            "Post-shift Collisions (per episode)",
            "collisions",
            3,
            _post_shift_collisions,
        ),
        Metric(
            "post_shift_case_collision_share",
            "Post-shift Collisions from Cases (%)",
            "%",
            1,
            _post_shift_case_share,
        ),
        # POGEMA's benchmark metrics (d2cbrl.metrics.benchmark), in percent as success is.
        Metric("isr", "ISR (%)", "%", 2, _benchmark("isr", 100.0)),
        Metric("csr", "CSR (%)", "%", 2, _benchmark("csr", 100.0)),
        Metric("sum_of_costs", "SoC (steps)", "steps", 1, _benchmark("sum_of_costs")),
        Metric("makespan", "Makespan (steps)", "steps", 1, _benchmark("makespan")),
        Metric("conflicts", "Conflicts / agent-episode", "conflicts", 2, _conflicts),
        # What the case memory takes part in (d2cbrl.metrics.received; beyond the paper).
        Metric(
            "case_free_share",
            "Agent-episodes with no Case Step (%)",
            "%",
            1,
            _case_free("share"),
        ),
        Metric(
            "case_free_success",
            "Success with no Case Step (%)",
            "%",
            1,
            _case_free("success"),
        ),
        Metric(
            "failures_without_cases",
            "Failures with no Case Step (%)",
            "%",
            1,
            _case_free("of_failures"),
        ),
        Metric(
            "cases_received",
            "Cases Received / agent-episode",
            "cases",
            2,
            _received("received"),
        ),
        Metric(
            "received_added_share",
            "Received: Added (%)",
            "%",
            1,
            _received("added_share", 100.0),
        ),
        Metric(
            "received_replaced_share",
            "Received: Replaced a Stored Case (%)",
            "%",
            1,
            _received("replaced_share", 100.0),
        ),
        Metric(
            "received_step_share",
            "Case Steps on Received Cases (%)",
            "%",
            1,
            _received("step_share", 100.0),
        ),
        Metric(
            "received_cases_trust",
            "Trust of Received Cases",
            "trust",
            3,
            _received("received_trust"),
        ),
        Metric("own_cases_trust", "Trust of Own Cases", "trust", 3, _received("own_trust")),
    )
}

#: The columns of :func:`adaptation_table`, in order.
ADAPTATION_METRICS: tuple[str, ...] = (
    "recovery_after_shift",
    "zero_shot_success_after_shift",
    "success_auc20_after_shift",
    "post_shift_collisions",
    "post_shift_case_collision_share",
)


#: The metrics of :func:`~d2cbrl.report.study_tables.improvement_table` (higher is better).
IMPROVEMENT_METRICS: tuple[str, ...] = ("success_rate", "average_reward")


def measure_run(run: Run) -> dict[str, float]:
    """Every metric of :data:`METRICS` that ``run`` has a value for (a run written before a
    column existed has none for the metrics that need it)."""
    return {m.id: value for m in METRICS.values() if (value := m.per_run(run)) is not None}
