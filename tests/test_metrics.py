"""Tests for d2cbrl.metrics: every expected value below is worked out by hand."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest

from d2cbrl.episodes import check_table
from d2cbrl.metrics import (
    aggregate_over_seeds,
    average_episode_length,
    average_recovery_after_shift,
    average_reward,
    average_steps_to_convergence,
    bootstrap_ci,
    iqm,
    mean_std,
    paired_bootstrap_ci,
    per_agent_average_reward,
    per_agent_success_rate,
    recovery_after_shift,
    steps_to_convergence,
    stored_cases,
    stored_cases_team,
    success_rate,
    summarize,
    total_steps,
    trim_mean,
)
from episode_rows import Row, make_row


def agent_rows(
    agent: int, episodes: list[tuple[int, int]], *, shortest_path: int = 10, layout: int = 0
) -> list[Row]:
    """Rows for one agent from (success, length) pairs, episodes numbered from 0."""
    return [
        make_row(e, agent, success=s, length=n, shortest_path=shortest_path, layout=layout)
        for e, (s, n) in enumerate(episodes)
    ]


def with_layouts(rows: list[Row], episodes_per_layout: int) -> list[Row]:
    """Set layout = episode // episodes_per_layout, as ShiftGrid's schedule does."""
    return [{**r, "layout": r["episode"] // episodes_per_layout} for r in rows]


G = (1, 15)  # good: success and length 15 <= 2 x 10
F = (0, 50)  # failure
LONG = (1, 21)  # success but 21 > 2 x 10


# --------------------------------------------------------------------------------------------
# Simple means
# --------------------------------------------------------------------------------------------


def simple_table() -> list[Row]:
    return [
        make_row(0, 0, **{"return": -10.0}, success=0, length=20, case_base_size=0),
        make_row(0, 1, **{"return": 40.0}, success=1, length=12, case_base_size=4),
        make_row(1, 0, **{"return": 45.5}, success=1, length=6, case_base_size=5),
        make_row(1, 1, **{"return": -3.5}, success=0, length=30, case_base_size=7),
        make_row(2, 0, **{"return": 30.0}, success=1, length=8, case_base_size=6),
        make_row(2, 1, **{"return": 48.0}, success=1, length=3, case_base_size=8),
    ]


def test_average_reward_is_mean_return_over_agents_and_episodes() -> None:
    # (-10 + 40 + 45.5 - 3.5 + 30 + 48) / 6 = 150 / 6
    assert average_reward(simple_table()) == pytest.approx(25.0)


def test_success_rate_is_fraction_of_agent_episode_rows() -> None:
    assert success_rate(simple_table()) == pytest.approx(4 / 6)


def test_stored_cases_is_mean_case_base_size_over_rows() -> None:
    assert stored_cases(simple_table()) == pytest.approx((0 + 4 + 5 + 7 + 6 + 8) / 6)


def test_per_agent_means_are_in_agent_order() -> None:
    rows = simple_table()
    np.testing.assert_allclose(per_agent_average_reward(rows), [65.5 / 3, 84.5 / 3])
    np.testing.assert_allclose(per_agent_success_rate(rows), [2 / 3, 2 / 3])


def test_total_steps_sums_the_longest_agent_of_each_episode() -> None:
    # episode maxima: max(20, 12) + max(6, 30) + max(8, 3) = 20 + 30 + 8
    assert total_steps(simple_table()) == 58
    assert average_episode_length(simple_table()) == pytest.approx(79 / 6)


def test_metrics_accept_rows_and_column_arrays_alike() -> None:
    rows = simple_table()
    columns = {name: [row[name] for row in rows] for name in rows[0]}
    checked = check_table(rows)
    assert average_reward(columns) == average_reward(checked) == average_reward(rows)
    assert summarize(columns) == summarize(checked) == summarize(rows)


def test_stored_cases_per_agent_and_for_the_team() -> None:
    # d2cbrl-like: each agent's own base; the team holds their sum.
    rows = [
        make_row(0, 0, case_base_size=2, team_case_base_size=5),
        make_row(0, 1, case_base_size=3, team_case_base_size=5),
        make_row(1, 0, case_base_size=4, team_case_base_size=9),
        make_row(1, 1, case_base_size=5, team_case_base_size=9),
    ]
    assert stored_cases(rows) == pytest.approx(3.5)
    assert stored_cases_team(rows) == pytest.approx(7.0)
    assert summarize(rows)["stored_cases_team"] == pytest.approx(7.0)


def test_a_table_from_before_the_team_count_has_no_team_value() -> None:
    rows = [make_row(e, a, v1=True, case_base_size=e + a) for e in range(2) for a in range(2)]
    assert stored_cases(rows) == pytest.approx(1.0)
    assert stored_cases_team(rows) is None
    summary = summarize(rows)
    assert summary["stored_cases_team"] is None
    assert summary["stored_cases"] == pytest.approx(1.0)


def test_summarize_validates_the_table_once(monkeypatch: pytest.MonkeyPatch) -> None:
    import d2cbrl.episodes

    calls = []
    check = d2cbrl.episodes._check_rows
    monkeypatch.setattr(d2cbrl.episodes, "_check_rows", lambda a: calls.append(1) or check(a))
    summarize(simple_table())
    assert len(calls) == 1  # at the entry; every metric inside trusts the checked table
    checked = check_table(simple_table())
    calls.clear()
    summarize(checked)
    average_reward(checked)
    assert calls == []


# --------------------------------------------------------------------------------------------
# Steps to convergence
# --------------------------------------------------------------------------------------------


def test_convergence_at_the_first_episode_costs_zero_steps() -> None:
    result = steps_to_convergence(agent_rows(0, [G, G, G, F]), window=3)
    assert result.steps.tolist() == [0]
    assert result.converged.tolist() == [True]


def test_convergence_later_counts_the_steps_before_the_run() -> None:
    rows = agent_rows(0, [(0, 40), (1, 30), G, G, G])
    result = steps_to_convergence(rows, window=3)
    assert result.steps.tolist() == [40 + 30]
    assert result.converged.tolist() == [True]


def test_convergence_is_per_agent() -> None:
    rows = agent_rows(0, [G, G, G, (0, 7), (0, 9)]) + agent_rows(1, [(0, 50), (0, 44), G, G, G])
    result = steps_to_convergence(rows, window=3)
    assert result.agent.tolist() == [0, 1]
    assert result.steps.tolist() == [0, 94]
    assert result.converged.tolist() == [True, True]


def test_never_converging_counts_all_steps_and_is_flagged() -> None:
    rows = agent_rows(0, [G, G, F, G, G, (0, 33)])
    result = steps_to_convergence(rows, window=3)
    assert result.steps.tolist() == [15 + 15 + 50 + 15 + 15 + 33]
    assert result.converged.tolist() == [False]
    summary = average_steps_to_convergence(rows, window=3)
    assert summary.mean == pytest.approx(143.0)
    assert summary.unconverged == 1


def test_a_single_failure_breaks_the_run() -> None:
    # G G F G G G: the run starting at episode 0 breaks at 2; the first full run starts at 3.
    result = steps_to_convergence(agent_rows(0, [G, G, F, G, G, G]), window=3)
    assert result.steps.tolist() == [15 + 15 + 50]
    assert result.converged.tolist() == [True]


def test_a_too_long_success_breaks_the_run() -> None:
    # length 21 > 2 x 10 although successful; length 20 = 2 x 10 still counts as good.
    rows = agent_rows(0, [G, LONG, (1, 20), (1, 20), G])
    result = steps_to_convergence(rows, window=3)
    assert result.steps.tolist() == [15 + 21]
    assert result.converged.tolist() == [True]


def test_length_factor_scales_the_bound() -> None:
    rows = agent_rows(0, [LONG, LONG, LONG])
    assert steps_to_convergence(rows, window=3).converged.tolist() == [False]
    assert steps_to_convergence(rows, window=3, length_factor=2.1).steps.tolist() == [0]


def test_a_run_cut_by_the_layout_end_does_not_count() -> None:
    # Layout 0 = episodes 0-4 ends with two good episodes; layout 1 starts with good ones.
    # Episodes 3, 4, 5 are consecutive good episodes but cross the shift.
    rows = with_layouts(agent_rows(0, [F, F, F, G, G, G, G, G, F, F]), episodes_per_layout=5)
    result = steps_to_convergence(rows, window=3)
    assert result.layout.tolist() == [0, 1]
    assert result.steps.tolist() == [50 * 3 + 15 * 2, 0]
    assert result.converged.tolist() == [False, True]


def test_a_layout_shorter_than_the_window_never_converges() -> None:
    result = steps_to_convergence(agent_rows(0, [G, G]), window=3)
    assert result.steps.tolist() == [30]
    assert result.converged.tolist() == [False]


def test_convergence_over_several_layouts_and_agents() -> None:
    agent0 = [G, G, F, F, G, G, G, F, G, G, G, G]  # layouts of 4 episodes
    agent1 = [F, G, G, G, F, F, F, F, G, G, G, (0, 5)]
    rows = with_layouts(agent_rows(0, agent0) + agent_rows(1, agent1), episodes_per_layout=4)
    result = steps_to_convergence(rows, window=3)
    assert result.agent.tolist() == [0, 0, 0, 1, 1, 1]
    assert result.layout.tolist() == [0, 1, 2, 0, 1, 2]
    # agent 0: layout 0 never (15+15+50+50); layout 1 at its first; layout 2 at its first.
    # agent 1: layout 0 after one failure (50); layout 1 never (4 x 50); layout 2 at its first.
    assert result.steps.tolist() == [130, 0, 0, 50, 200, 0]
    assert result.converged.tolist() == [False, True, True, True, False, True]
    summary = average_steps_to_convergence(rows, window=3)
    assert summary.mean == pytest.approx((130 + 50 + 200) / 6)
    assert summary.unconverged == 2


def test_convergence_uses_episode_order_not_row_order() -> None:
    rows = agent_rows(0, [(0, 40), G, G, G])
    assert steps_to_convergence(rows[::-1], window=3).steps.tolist() == [40]


def test_convergence_default_window_is_ten() -> None:
    rows = agent_rows(0, [F] + [G] * 10)
    assert steps_to_convergence(rows).steps.tolist() == [50]
    assert steps_to_convergence(rows[:10]).converged.tolist() == [False]


# --------------------------------------------------------------------------------------------
# Recovery after a shift
# --------------------------------------------------------------------------------------------


def shifted(agent_successes: list[list[int]], episodes_per_layout: int) -> list[Row]:
    rows = []
    for agent, successes in enumerate(agent_successes):
        rows += agent_rows(agent, [(s, 15) for s in successes])
    return with_layouts(rows, episodes_per_layout)


def test_recovery_at_exactly_the_window() -> None:
    rows = shifted([[0, 0, 0, 0, 1, 1, 1, 0]], episodes_per_layout=4)
    result = recovery_after_shift(rows, window=3, threshold=1.0)
    assert result.layout.tolist() == [1]  # layout 0 follows no shift
    assert result.episodes.tolist() == [3]
    assert result.censored.tolist() == [False]


def test_recovery_later_counts_episodes_since_the_shift() -> None:
    # layout 1 = 0 1 0 1 1 1: windows of 3 have rates 1/3, 2/3 -> reaches 0.6 at episode 4.
    rows = shifted([[1] * 6 + [0, 1, 0, 1, 1, 1]], episodes_per_layout=6)
    result = recovery_after_shift(rows, window=3, threshold=0.6)
    assert result.episodes.tolist() == [4]
    assert average_recovery_after_shift(rows, window=3, threshold=0.6).mean == 4.0


def test_recovery_threshold_is_inclusive_at_eight_of_ten() -> None:
    # Default window 10, threshold 0.8: 8 successes in the first 10 episodes suffice.
    rows = shifted([[1] * 12 + [0, 0] + [1] * 8 + [0, 0]], episodes_per_layout=12)
    assert recovery_after_shift(rows).episodes.tolist() == [10]
    # 7 of 10 in every window do not.
    pattern = [0, 1, 1, 0, 1, 1, 0, 1, 1, 1] * 2
    rows = shifted([[1] * 20 + pattern], episodes_per_layout=20)
    result = recovery_after_shift(rows)
    assert result.episodes.tolist() == [20]
    assert result.censored.tolist() == [True]


def test_recovery_never_reached_is_censored_at_the_layout_length() -> None:
    rows = shifted([[1] * 5 + [1, 0, 1, 0, 1], [1] * 5 + [1, 1, 1, 0, 0]], episodes_per_layout=5)
    result = recovery_after_shift(rows, window=3, threshold=1.0)
    assert result.agent.tolist() == [0, 1]
    assert result.episodes.tolist() == [5, 3]
    assert result.censored.tolist() == [True, False]
    summary = average_recovery_after_shift(rows, window=3, threshold=1.0)
    assert summary.mean == pytest.approx(4.0)
    assert summary.censored == 1


def test_recovery_in_a_layout_shorter_than_the_window_is_censored() -> None:
    rows = shifted([[1, 1, 1, 1, 1, 1]], episodes_per_layout=4)  # layout 1 has 2 episodes
    result = recovery_after_shift(rows, window=3, threshold=0.5)
    assert result.episodes.tolist() == [2]
    assert result.censored.tolist() == [True]


def test_recovery_over_several_shifts_and_agents() -> None:
    rows = shifted(
        [[0, 0, 0, 1, 1, 0, 1, 1, 1], [0, 0, 0, 0, 1, 1, 0, 0, 0]], episodes_per_layout=3
    )
    result = recovery_after_shift(rows, window=2, threshold=1.0)
    assert result.agent.tolist() == [0, 0, 1, 1]
    assert result.layout.tolist() == [1, 2, 1, 2]
    assert result.episodes.tolist() == [2, 2, 3, 3]
    assert result.censored.tolist() == [False, False, False, True]


def test_no_shift_gives_no_recovery() -> None:
    rows = shifted([[0, 1, 1, 1]], episodes_per_layout=100)
    result = recovery_after_shift(rows, window=2)
    assert result.episodes.size == 0
    assert average_recovery_after_shift(rows, window=2) == (None, 0)
    assert summarize(rows)["recovery_after_shift"] is None


# --------------------------------------------------------------------------------------------
# summarize
# --------------------------------------------------------------------------------------------

SUMMARY_KEYS = {
    "average_reward",
    "success_rate",
    "average_steps_to_convergence",
    "unconverged_layouts",
    "recovery_after_shift",
    "censored_recoveries",
    "stored_cases",
    "stored_cases_team",
    "n_episodes",
    "n_agents",
    "total_steps",
    "per_agent_average_reward",
    "per_agent_success_rate",
    "zero_shot_success_after_shift",
    "success_auc20_after_shift",
    "post_shift_failure_rate",
    "post_shift_collisions",
    "post_shift_case_collision_share",
    "post_shift_length",
}


def summary_table() -> list[Row]:
    """2 agents, 4 episodes, layouts of 2 episodes."""
    rows = []
    spec = {  # agent -> per episode (success, length, return, case_base_size)
        0: [(0, 50, -50.0, 1), (1, 15, 35.0, 2), (1, 12, 38.0, 3), (1, 12, 38.0, 4)],
        1: [(1, 14, 36.0, 2), (1, 13, 37.0, 3), (0, 50, -50.0, 4), (1, 18, 32.0, 5)],
    }
    for agent, episodes in spec.items():
        for e, (s, n, ret, size) in enumerate(episodes):
            rows.append(
                make_row(
                    e,
                    agent,
                    success=s,
                    length=n,
                    case_base_size=size,
                    layout=e // 2,
                    **{"return": ret},
                )
            )
    return rows


def test_summarize_values_keys_and_json() -> None:
    summary = summarize(
        summary_table(), convergence_window=1, recovery_window=1, recovery_threshold=1.0
    )
    assert set(summary) == SUMMARY_KEYS
    assert json.loads(json.dumps(summary)) == summary
    assert summary["average_reward"] == pytest.approx((61.0 + 55.0) / 8)
    assert summary["success_rate"] == pytest.approx(6 / 8)
    # window 1: agent 0 layout 0 converges at episode 1 (50 steps), layout 1 at once (0);
    # agent 1 layout 0 at once (0), layout 1 at episode 3 (50 steps).
    assert summary["average_steps_to_convergence"] == pytest.approx(100 / 4)
    assert summary["unconverged_layouts"] == 0
    # layout 1: agent 0 recovers at its first episode, agent 1 at its second.
    assert summary["recovery_after_shift"] == pytest.approx(1.5)
    assert summary["censored_recoveries"] == 0
    assert summary["stored_cases"] == pytest.approx(24 / 8)
    assert summary["n_episodes"] == 4
    assert summary["n_agents"] == 2
    assert summary["total_steps"] == 50 + 15 + 50 + 18
    assert summary["per_agent_average_reward"] == pytest.approx([61 / 4, 55 / 4])
    assert summary["per_agent_success_rate"] == pytest.approx([0.75, 0.75])


def test_summarize_returns_only_plain_python_types() -> None:
    summary = summarize(summary_table())
    for key, value in summary.items():
        if isinstance(value, list):
            assert all(type(v) is float for v in value), key
        else:
            assert type(value) in (float, int, type(None)), key
    assert type(summary["total_steps"]) is int
    assert type(summary["unconverged_layouts"]) is int
    # Defaults (window 10) on 2-episode layouts: nothing converges or recovers.
    assert summary["unconverged_layouts"] == 4
    assert summary["censored_recoveries"] == 2
    assert summary["average_steps_to_convergence"] == pytest.approx((65 + 24 + 27 + 68) / 4)
    assert summary["recovery_after_shift"] == pytest.approx(2.0)


# --------------------------------------------------------------------------------------------
# Input validation
# --------------------------------------------------------------------------------------------


def test_empty_table_is_rejected() -> None:
    for metric in (average_reward, success_rate, stored_cases, summarize, steps_to_convergence):
        with pytest.raises(ValueError, match="empty"):
            metric([])


@pytest.mark.parametrize("window", [0, -1, 1.5, True])
def test_bad_window_is_rejected(window: Any) -> None:
    rows = agent_rows(0, [G])
    with pytest.raises(ValueError, match="window"):
        steps_to_convergence(rows, window=window)
    with pytest.raises(ValueError, match="window"):
        recovery_after_shift(rows, window=window)


@pytest.mark.parametrize("threshold", [0.0, -0.5, 1.01, math.nan])
def test_bad_threshold_is_rejected(threshold: float) -> None:
    with pytest.raises(ValueError, match="threshold"):
        recovery_after_shift(agent_rows(0, [G]), threshold=threshold)


@pytest.mark.parametrize("length_factor", [0.0, -2.0, math.inf, math.nan])
def test_bad_length_factor_is_rejected(length_factor: float) -> None:
    with pytest.raises(ValueError, match="length_factor"):
        steps_to_convergence(agent_rows(0, [G]), length_factor=length_factor)


def test_bad_arguments_are_rejected_before_looking_at_the_table() -> None:
    with pytest.raises(ValueError, match="recovery_threshold"):
        summarize([], recovery_threshold=2.0)


# --------------------------------------------------------------------------------------------
# Aggregation over seeds
# --------------------------------------------------------------------------------------------


def test_mean_std_uses_the_sample_std() -> None:
    mean, std = mean_std([1.0, 2.0, 3.0, 4.0])
    assert mean == pytest.approx(2.5)
    assert std == pytest.approx(math.sqrt(5.0 / 3.0))  # sum of squares 5, n - 1 = 3
    assert mean_std([7.0]) == (7.0, 0.0)


@pytest.mark.parametrize("values", [[], [1.0, math.nan], [[1.0, 2.0]], ["a"]])
def test_bad_values_are_rejected(values: Any) -> None:
    with pytest.raises(ValueError, match="values"):
        mean_std(values)
    with pytest.raises(ValueError, match="values"):
        iqm(values)


@pytest.mark.parametrize(
    ("values", "expected"),
    [
        ([1.0], 1.0),
        ([1.0, 5.0], 3.0),  # int(0.25 * 2) = 0: nothing cut
        ([1.0, 2.0, 9.0], 4.0),  # int(0.75) = 0
        ([100.0, 2.0, 3.0, 1.0], 2.5),  # cut 1 each end -> 2, 3
        ([5.0, 1.0, 4.0, 2.0, 30.0], 11.0 / 3.0),  # int(1.25) = 1 -> 2, 4, 5
        ([7.0, 0.0, 6.0, 1.0, 5.0, 2.0, 4.0, 3.0], 3.5),  # cut 2 -> 2, 3, 4, 5
        ([100.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, -50.0], 4.5),  # int(2.5) = 2 -> 2..7
    ],
)
def test_iqm_follows_scipy_trim_mean_quarter(values: list[float], expected: float) -> None:
    assert iqm(values) == pytest.approx(expected)
    assert trim_mean(values, 0.25) == pytest.approx(expected)


def test_trim_mean_other_proportions() -> None:
    values = [float(v) for v in range(10)] + [1000.0]
    assert trim_mean(values, 0.0) == pytest.approx(sum(values) / 11)
    assert trim_mean(values, 0.1) == pytest.approx(sum(range(1, 10)) / 9)  # int(1.1) = 1
    for bad in (0.5, -0.1, math.nan):
        with pytest.raises(ValueError, match="proportion_to_cut"):
            trim_mean(values, bad)


def test_bootstrap_ci_contains_the_statistic_and_is_seeded() -> None:
    values = [0.1, 0.5, 0.45, 0.9, 0.3, 0.62, 0.71, 0.2]
    low, high = bootstrap_ci(values, np.mean, np.random.default_rng(0))
    assert low < float(np.mean(values)) < high
    assert bootstrap_ci(values, np.mean, np.random.default_rng(0)) == (low, high)
    assert bootstrap_ci(values, np.mean, np.random.default_rng(1)) != (low, high)
    low_iqm, high_iqm = bootstrap_ci(values, iqm, np.random.default_rng(0))
    assert low_iqm <= iqm(values) <= high_iqm


def test_bootstrap_ci_width_matches_the_normal_approximation() -> None:
    # For the mean of n normal values the 95 % CI is about mean ± 1.96 σ / sqrt(n).
    values = np.random.default_rng(42).normal(3.0, 2.0, size=400)
    low, high = bootstrap_ci(values, np.mean, np.random.default_rng(7))
    half_width = 1.96 * np.std(values, ddof=1) / math.sqrt(values.size)
    assert (high - low) / 2 == pytest.approx(half_width, rel=0.1)
    assert (low + high) / 2 == pytest.approx(np.mean(values), abs=0.1 * half_width)


def test_bootstrap_ci_higher_confidence_is_wider() -> None:
    values = [1.0, 4.0, 2.0, 8.0, 5.0, 7.0]
    narrow = bootstrap_ci(values, np.mean, np.random.default_rng(3), confidence=0.5)
    wide = bootstrap_ci(values, np.mean, np.random.default_rng(3), confidence=0.99)
    assert wide[0] < narrow[0] < narrow[1] < wide[1]


def test_bootstrap_ci_of_constant_values_is_a_point() -> None:
    assert bootstrap_ci([2.5, 2.5, 2.5], np.mean, np.random.default_rng(0)) == (2.5, 2.5)
    assert bootstrap_ci([4.0], iqm, np.random.default_rng(0)) == (4.0, 4.0)  # one seed


def test_bootstrap_ci_is_the_percentile_bootstrap_of_these_draws() -> None:
    """The numbers of the hand-written bootstrap it replaced: same draws, same quantiles."""
    values = np.array([0.1, 0.5, 0.45, 0.9, 0.3, 0.62, 0.71, 0.2])
    draws = np.random.default_rng(5).integers(0, values.size, size=(2000, values.size))
    expected = np.quantile([iqm(values[d]) for d in draws], [0.025, 0.975])
    assert bootstrap_ci(values, iqm, np.random.default_rng(5)) == pytest.approx(expected)


@pytest.mark.parametrize("n", [3, 9, 15])
def test_a_vectorised_paired_statistic_gives_the_per_resample_numbers(n: int) -> None:
    """One call over every resample (``axis=-1``) gives the CI of calling the statistic once per
    resample, to the bit; a statistic that ignored the axis would give one number instead."""
    rng = np.random.default_rng(n)
    a, b = rng.normal(size=n) * 100, rng.normal(size=n) * 100

    def reduction(x: np.ndarray, y: np.ndarray, axis: int = -1) -> Any:
        return 100.0 * (np.mean(x, axis=axis) - np.mean(y, axis=axis)) / np.mean(x, axis=axis)

    one_by_one = paired_bootstrap_ci(a, b, lambda x, y: float(reduction(x, y)), _rng(4))
    at_once = paired_bootstrap_ci(a, b, reduction, _rng(4), vectorized=True)
    assert at_once == one_by_one
    draws = _rng(4).integers(0, n, size=(2000, n))
    expected = np.quantile([reduction(a[d], b[d]) for d in draws], [0.025, 0.975])
    assert at_once == pytest.approx(expected)  # the pairs are resampled together


def _rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(seed)


def test_bootstrap_ci_rejects_bad_arguments() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="n_resamples"):
        bootstrap_ci([1.0, 2.0], np.mean, rng, n_resamples=0)
    for confidence in (0.0, 1.0, 1.5):
        with pytest.raises(ValueError, match="confidence"):
            bootstrap_ci([1.0, 2.0], np.mean, rng, confidence=confidence)
    with pytest.raises(ValueError, match="rng"):
        bootstrap_ci([1.0, 2.0], np.mean, 0)  # type: ignore[arg-type]


def test_aggregate_over_seeds() -> None:
    values = [10.0, 12.0, 11.0, 30.0, 9.0]
    result = aggregate_over_seeds(values, np.random.default_rng(0), n_resamples=500)
    assert result.n == 5
    assert (result.mean, result.std) == mean_std(values)
    assert result.iqm == pytest.approx(11.0)  # cut 1 each end -> 10, 11, 12
    assert result.iqm_ci_low <= result.iqm <= result.iqm_ci_high
    assert json.dumps(result._asdict())


def test_probability_of_improvement_on_hand_made_numbers() -> None:
    from d2cbrl.metrics import probability_of_improvement, probability_of_improvement_ci

    # x = (1, 3), y = (2, 3): pairs 1>2 no, 1>3 no, 3>2 yes, 3=3 half → 1.5 / 4.
    assert probability_of_improvement([1, 3], [2, 3]) == 0.375
    assert probability_of_improvement([2, 3], [1, 3]) == 0.625  # P(X>Y) + P(Y>X) = 1
    assert probability_of_improvement([5, 6, 7], [1, 2]) == 1.0
    assert probability_of_improvement([1.0], [1.0]) == 0.5
    low, high = probability_of_improvement_ci([5, 6, 7], [1, 2], np.random.default_rng(0))
    assert low == high == 1.0  # every resample still has X above Y
    low, high = probability_of_improvement_ci(
        [1, 3], [2, 3], np.random.default_rng(0), n_resamples=500
    )
    assert 0.0 <= low <= 0.375 <= high <= 1.0
    again = probability_of_improvement_ci([1, 3], [2, 3], np.random.default_rng(0), n_resamples=500)
    assert again == (low, high)
    with pytest.raises(ValueError, match="y"):
        probability_of_improvement([1], [])


def test_average_probability_of_improvement_is_the_mean_over_tasks_with_a_stratified_ci() -> None:
    from d2cbrl.metrics import (
        average_probability_of_improvement,
        average_probability_of_improvement_ci,
        probability_of_improvement_ci,
    )

    # Task 1: X above Y on every pair (1.0); task 2: 1.5 of 4 pairs (0.375) → mean 0.6875.
    tasks = [([5, 6], [1, 2]), ([1, 3], [2, 3])]
    assert average_probability_of_improvement(tasks) == 0.6875
    assert average_probability_of_improvement([([1, 2], [5, 6]), ([5, 6], [1, 2])]) == 0.5
    # One task: exactly the one-task CI (same draws from the same generator).
    one = average_probability_of_improvement_ci(
        [([1, 3], [2, 3])], np.random.default_rng(7), n_resamples=300
    )
    assert one == probability_of_improvement_ci([1, 3], [2, 3], np.random.default_rng(7), 300)
    # Task 1 is 1.0 in every resample, task 2 in [0, 1]: the mean lies in [0.5, 1].
    low, high = average_probability_of_improvement_ci(tasks, np.random.default_rng(0))
    assert 0.5 <= low <= 0.6875 <= high <= 1.0
    assert low < high
    # Stratified: a resample never mixes tasks, so two tasks with X always above Y give 1.
    assert average_probability_of_improvement_ci(
        [([5, 6], [1, 2]), ([9], [8, 7])], np.random.default_rng(0)
    ) == (1.0, 1.0)
    with pytest.raises(ValueError, match="tasks"):
        average_probability_of_improvement([])
    with pytest.raises(ValueError, match="tasks"):
        average_probability_of_improvement_ci([], np.random.default_rng(0))
