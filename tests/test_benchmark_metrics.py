"""POGEMA's benchmark metrics per episode (d2cbrl.metrics.benchmark), pinned on hand-made
rows: an episode where every agent arrives, one where one of three fails, one where all fail."""

from __future__ import annotations

import numpy as np
import pytest

from d2cbrl import metrics
from d2cbrl.episodes import V1_COLUMNS
from episode_rows import make_row

# (episode, agent, success, length): three agents, horizon 20; an agent that arrives leaves.
OUTCOMES = [
    (0, 0, 1, 4),
    (0, 1, 1, 7),
    (0, 2, 1, 5),  # all arrive: ISR 1, CSR 1, SoC 16, makespan 7
    (1, 0, 1, 3),
    (1, 1, 0, 20),
    (1, 2, 1, 9),  # one fails (acted to the horizon): ISR 2/3, CSR 0, SoC 32, makespan 20
    (2, 0, 0, 20),
    (2, 1, 0, 20),
    (2, 2, 0, 20),  # none arrives: ISR 0, CSR 0, SoC 60, makespan 20
]


def _rows(conflicts: tuple[int, ...] = (0,) * 9) -> list[dict[str, object]]:
    return [
        make_row(e, a, success=s, length=n, conflicts=c)
        for (e, a, s, n), c in zip(OUTCOMES, conflicts, strict=True)
    ]


def test_isr_and_csr_per_episode() -> None:
    rows = _rows()
    assert metrics.isr(rows).tolist() == [1.0, 2 / 3, 0.0]
    assert metrics.csr(rows).tolist() == [1.0, 0.0, 0.0]


def test_sum_of_costs_and_makespan_per_episode() -> None:
    rows = _rows()
    assert metrics.sum_of_costs(rows).tolist() == [16, 32, 60]
    assert metrics.makespan(rows).tolist() == [7, 20, 20]
    # the makespan is the episode's length: the run's total steps are the makespans summed
    assert metrics.makespan(rows).sum() == metrics.total_steps(rows)


def test_a_run_averages_over_its_episodes_and_its_mean_isr_is_its_success_rate() -> None:
    rows = _rows()
    summary = metrics.average_benchmark(rows)
    assert summary.isr == pytest.approx(5 / 9)
    assert summary.isr == pytest.approx(metrics.success_rate(rows))
    assert summary.csr == pytest.approx(1 / 3)
    assert summary.sum_of_costs == pytest.approx(36.0)
    assert summary.makespan == pytest.approx(47 / 3)


def test_episodes_come_in_ascending_order_whatever_the_row_order() -> None:
    rows = _rows()[::-1]
    assert metrics.isr(rows).tolist() == [1.0, 2 / 3, 0.0]
    assert metrics.sum_of_costs(rows).tolist() == [16, 32, 60]


def test_conflicts_per_agent_episode_only_where_the_table_has_the_column() -> None:
    rows = _rows(conflicts=(0, 2, 0, 1, 5, 0, 0, 0, 1))
    assert metrics.conflicts_per_agent_episode(rows) == pytest.approx(1.0)
    old = [make_row(e, a, v1=True, success=s, length=n) for e, a, s, n in OUTCOMES]
    assert "conflicts" not in V1_COLUMNS
    assert metrics.conflicts_per_agent_episode(old) is None
    assert metrics.csr(old).tolist() == [1.0, 0.0, 0.0]  # the others need only success, length


def test_columns_give_what_rows_give() -> None:
    rows = _rows()
    columns = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    assert metrics.average_benchmark(columns) == metrics.average_benchmark(rows)
