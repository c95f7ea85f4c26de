"""Adaptation per shift (docs/design.md#adaptation): recovery, zero-shot success, AUC20 and the
post-shift
anatomy, on a hand-made table whose every expected value is worked out by hand below."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from d2cbrl.episodes import read_table, write_episodes_csv
from d2cbrl.metrics import (
    adaptation_after_shift,
    average_adaptation_after_shift,
    average_post_shift_anatomy,
    by_episode_after_shift,
    post_shift_anatomy,
    recovery_after_shift,
    shift_means,
    summarize,
)
from episode_rows import Row, make_row

# Two agents, three layouts of 12 episodes (episodes 0-11, 12-23, 24-35): two shifts.
# Per (agent, layout ≥ 1), the successes of the layout's 12 episodes in order:
SUCCESS = {
    # recovery (window 10, 0.8): windows of 10 sum to 7, 8 -> 11; zero-shot 0; AUC 9/12
    (0, 1): [0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1],
    # every window sums to 5: never recovers, censored at 12; zero-shot 1; AUC 6/12
    (0, 2): [1, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1, 0],
    # the first window sums to 10 -> 10; zero-shot 1; AUC 10/12
    (1, 1): [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0],
    # windows sum to 6, 7, 8 -> 12, at the layout's last episode, *not* censored; zero-shot 0;
    # AUC 8/12
    (1, 2): [0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1],
}
# Collisions, and those from a case's action, per episode of the layout; episodes 10 and 11
# are past the post-shift window of 10 and must not count.
COLLISIONS = {
    (0, 1): [2, 0, 1, 0, 0, 0, 0, 0, 0, 0, 5, 0],  # 3 in the window
    (0, 2): [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 4],  # 0
    (1, 1): [1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0],  # 4
    (1, 2): [0, 0, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0],  # 3
}
CASE_COLLISIONS = {
    (0, 1): [1, 0, 1, 0, 0, 0, 0, 0, 0, 0, 5, 0],  # 2
    (0, 2): [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 4],  # 0
    (1, 1): [0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],  # 1
    (1, 2): [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],  # 0
}
SUCCESS_LENGTH, FAILURE_LENGTH = 8, 20


def hand_table(*, v1: bool = False) -> list[Row]:
    """The table above, in episode order; layout 0 (no shift before it) is all failures with
    many collisions and long episodes, so that counting it would change every number."""
    rows = []
    for episode in range(36):
        layout, t = divmod(episode, 12)
        for agent in (0, 1):
            if layout == 0:
                success, collisions, from_cases = 0, 9, 9
            else:
                success = SUCCESS[(agent, layout)][t]
                collisions = COLLISIONS[(agent, layout)][t]
                from_cases = CASE_COLLISIONS[(agent, layout)][t]
            extra = {} if v1 else {"case_collisions": from_cases}
            rows.append(
                make_row(
                    episode,
                    agent,
                    v1=v1,
                    success=success,
                    length=SUCCESS_LENGTH if success else (50 if layout == 0 else FAILURE_LENGTH),
                    collisions=collisions,
                    layout=layout,
                    **extra,
                )
            )
    return rows


def test_adaptation_per_agent_and_shift_equals_the_hand_computed_values() -> None:
    result = adaptation_after_shift(hand_table())
    assert result.agent.tolist() == [0, 0, 1, 1]
    assert result.layout.tolist() == [1, 2, 1, 2]
    assert result.recovery.tolist() == [11, 12, 10, 12]
    assert result.censored.tolist() == [False, True, False, False]
    assert result.zero_shot.tolist() == [0, 1, 1, 0]
    # The layouts have 12 < 20 episodes: the AUC is the mean over all 12.
    assert result.auc20 == pytest.approx([9 / 12, 6 / 12, 10 / 12, 8 / 12])


def test_adaptation_reuses_the_recovery_rule() -> None:
    table = hand_table()
    for window, threshold in ((10, 0.8), (3, 1.0), (5, 0.6)):
        result = adaptation_after_shift(table, window=window, threshold=threshold)
        recovery = recovery_after_shift(table, window=window, threshold=threshold)
        assert result.recovery.tolist() == recovery.episodes.tolist()
        assert result.censored.tolist() == recovery.censored.tolist()
    # window 3, threshold 1.0: (0, 1) first has 3 successes in a row at episodes 4-6 -> 6.
    assert adaptation_after_shift(table, window=3, threshold=1.0).recovery[0] == 6


def test_team_means_per_shift() -> None:
    means = shift_means(adaptation_after_shift(hand_table()))
    assert means.layout.tolist() == [1, 2]
    assert means.recovery == pytest.approx([(11 + 10) / 2, (12 + 12) / 2])
    assert means.zero_shot == pytest.approx([0.5, 0.5])
    assert means.auc20 == pytest.approx([19 / 24, 14 / 24])


def test_run_level_adaptation_means() -> None:
    summary = average_adaptation_after_shift(hand_table())
    assert summary.recovery == pytest.approx(45 / 4)  # (11 + 12 + 10 + 12) / 4, censored in
    assert summary.zero_shot == pytest.approx(2 / 4)
    assert summary.auc20 == pytest.approx(33 / 48)


def test_post_shift_anatomy_looks_at_the_first_ten_episodes_only() -> None:
    result = post_shift_anatomy(hand_table())
    assert result.agent.tolist() == [0, 0, 1, 1]
    assert result.layout.tolist() == [1, 2, 1, 2]
    assert result.episodes.tolist() == [10, 10, 10, 10]
    # failures among the first 10: 3, 5, 0, 4
    assert result.failure_rate == pytest.approx([0.3, 0.5, 0.0, 0.4])
    assert result.collisions == pytest.approx([0.3, 0.0, 0.4, 0.3])
    assert result.case_collisions == pytest.approx([0.2, 0.0, 0.1, 0.0])
    # 3 failures x 20 + 7 successes x 8 = 116 steps; 5 x 20 + 5 x 8 = 140; 80; 4 x 20 + 6 x 8
    assert result.length == pytest.approx([11.6, 14.0, 8.0, 12.8])


def test_run_level_post_shift_anatomy() -> None:
    summary = average_post_shift_anatomy(hand_table())
    assert summary.failure_rate == pytest.approx(1.2 / 4)
    assert summary.collisions == pytest.approx(1.0 / 4)
    # 2 + 0 + 1 + 0 of the 3 + 0 + 4 + 3 post-shift collisions came from a case's action
    assert summary.case_collision_share == pytest.approx(3 / 10)
    assert summary.length == pytest.approx(46.4 / 4)


def test_summarize_of_a_hand_made_episodes_csv(tmp_path: Path) -> None:
    path = tmp_path / "episodes.csv"
    write_episodes_csv(hand_table(), path)
    summary = summarize(read_table(path))
    assert json.loads(json.dumps(summary, allow_nan=False)) == summary
    assert summary["recovery_after_shift"] == pytest.approx(45 / 4)
    assert summary["censored_recoveries"] == 1
    assert summary["zero_shot_success_after_shift"] == pytest.approx(0.5)
    assert summary["success_auc20_after_shift"] == pytest.approx(33 / 48)
    assert summary["post_shift_failure_rate"] == pytest.approx(0.3)
    assert summary["post_shift_collisions"] == pytest.approx(0.25)
    assert summary["post_shift_case_collision_share"] == pytest.approx(0.3)
    assert summary["post_shift_length"] == pytest.approx(11.6)


def test_summarize_passes_the_recovery_settings_on() -> None:
    summary = summarize(hand_table(), recovery_window=3, recovery_threshold=1.0)
    expected = adaptation_after_shift(hand_table(), window=3, threshold=1.0)
    assert summary["recovery_after_shift"] == pytest.approx(float(np.mean(expected.recovery)))
    # zero-shot and AUC20 do not depend on the recovery rule
    assert summary["zero_shot_success_after_shift"] == pytest.approx(0.5)


def test_auc20_stops_at_twenty_episodes_in_a_longer_layout() -> None:
    # one agent, layouts of 25 episodes: 15 of the first 20 after the shift succeed, then 5 more
    after = [0] * 5 + [1] * 15 + [1] * 5
    rows = [
        make_row(e, 0, success=1 if e < 25 else after[e - 25], layout=e // 25) for e in range(50)
    ]
    result = adaptation_after_shift(rows)
    assert result.auc20.tolist() == [0.75]  # not 20 / 25
    assert result.zero_shot.tolist() == [0]
    assert result.recovery.tolist() == [13]  # episodes 4-13 hold 8 successes
    assert post_shift_anatomy(rows).failure_rate.tolist() == [0.5]


def test_a_layout_shorter_than_the_windows() -> None:
    # layouts of 12 episodes, but the run stops 4 episodes into layout 1
    rows = [make_row(e, 0, success=int(e in (12, 14)), layout=e // 12) for e in range(16)]
    result = adaptation_after_shift(rows)
    assert result.recovery.tolist() == [4] and result.censored.tolist() == [True]
    assert result.zero_shot.tolist() == [1]
    assert result.auc20.tolist() == [0.5]  # 2 of its 4 episodes
    anatomy = post_shift_anatomy(rows)
    assert anatomy.episodes.tolist() == [4]
    assert anatomy.failure_rate.tolist() == [0.5]


def test_a_run_without_a_shift_has_no_adaptation() -> None:
    rows = [make_row(e, a, success=e % 2, collisions=1) for e in range(30) for a in (0, 1)]
    assert adaptation_after_shift(rows).agent.size == 0
    assert shift_means(adaptation_after_shift(rows)).layout.size == 0
    assert average_adaptation_after_shift(rows) == (None, None, None)
    assert average_post_shift_anatomy(rows) == (None, None, None, None)
    summary = summarize(rows)
    for key in (
        "recovery_after_shift",
        "zero_shot_success_after_shift",
        "success_auc20_after_shift",
        "post_shift_failure_rate",
        "post_shift_collisions",
        "post_shift_case_collision_share",
        "post_shift_length",
    ):
        assert summary[key] is None, key


def test_an_old_table_has_no_case_collision_share() -> None:
    rows = hand_table(v1=True)  # 17 columns: no case_collisions
    anatomy = post_shift_anatomy(rows)
    assert np.isnan(anatomy.case_collisions).all()
    summary = summarize(rows)
    assert summary["post_shift_case_collision_share"] is None
    assert summary["post_shift_collisions"] == pytest.approx(0.25)  # the rest is there
    assert summary["zero_shot_success_after_shift"] == pytest.approx(0.5)
    assert not any(isinstance(v, float) and math.isnan(v) for v in summary.values())


def test_no_post_shift_collision_has_no_share_rather_than_nan() -> None:
    rows = [{**r, "collisions": 0, "case_collisions": 0} for r in hand_table()]
    summary = summarize(rows)
    assert summary["post_shift_collisions"] == 0.0
    assert summary["post_shift_case_collision_share"] is None


def test_by_episode_after_shift_bins_the_places_in_each_layout_after_a_shift() -> None:
    bins = ((1, 1), (2, 3), (4, 10), (11, None), (13, None))
    values = by_episode_after_shift(hand_table(), "case_collisions", bins)
    # place 1: 1, 0, 0, 0 → 1/4; places 2-3: (0, 1) + (0, 0) + (1, 0) + (0, 0) → 2/8;
    # places 4-10: none in 28 episodes; places 11-12: (5, 0) + (0, 4) + 0 + 0 → 9/8;
    # place 13+: no layout is that long. Layout 0 (9 per episode) never counts.
    assert values[:4].tolist() == [0.25, 0.25, 0.0, 1.125]
    assert math.isnan(values[4])
    collisions = by_episode_after_shift(hand_table(), "collisions", ((1, None),))
    assert collisions.tolist() == [sum(map(sum, COLLISIONS.values())) / 48]


def test_by_episode_after_shift_without_a_shift_or_the_column() -> None:
    rows = [make_row(e, 0, success=1) for e in range(12)]
    assert np.isnan(by_episode_after_shift(rows, "collisions")).all()
    with pytest.raises(ValueError, match="no column 'case_collisions'"):
        by_episode_after_shift(hand_table(v1=True), "case_collisions")
