"""The statistics across settings that Fig. 6's claims use: the sign test of the gains and
their rank trend over N or G (hand-computed numbers)."""

from __future__ import annotations

import math

import pytest

from d2cbrl.metrics import rank_trend, sign_test


def test_the_sign_test_counts_positive_among_nonzero_and_gives_binomial_tails() -> None:
    result = sign_test([1.0, 2.0, 3.0, -1.0, 0.0])  # the zero is dropped: 3 of 4 positive
    assert (result.positive, result.compared) == (3, 4)
    assert result.p_greater == pytest.approx(5 / 16)  # P(X ≥ 3), X ~ Binomial(4, 1/2)
    assert result.p_less == pytest.approx(15 / 16)  # P(X ≤ 3)


def test_the_sign_test_of_nine_gains_all_positive() -> None:
    result = sign_test([0.5] * 9)
    assert result.p_greater == pytest.approx(1 / 512) and result.p_less == pytest.approx(1.0)


def test_the_sign_test_without_a_nonzero_difference_shows_nothing() -> None:
    assert tuple(sign_test([0.0, 0.0])) == (0, 0, 1.0, 1.0)


def test_the_rank_trend_with_ties_is_spearmans_rho_with_the_t_tail() -> None:
    # ranks of x: 1.5 1.5 3.5 3.5, of y: 1 2 3 4 → ρ = 4 / √20; t = ρ √(2 / (1 − ρ²)) = 2√2,
    # and with 2 degrees of freedom P(T > t) = (1 − t / √(t² + 2)) / 2 = (1 − ρ) / 2
    trend = rank_trend([2, 2, 4, 4], [1, 2, 3, 4])
    rho = 4 / math.sqrt(20)
    assert trend.rho == pytest.approx(rho)
    assert trend.p_increasing == pytest.approx((1 - rho) / 2)
    assert trend.p_decreasing == pytest.approx(1 - (1 - rho) / 2)
    assert trend.n == 4


def test_a_falling_series_has_a_decreasing_trend() -> None:
    trend = rank_trend([1, 2, 3, 4, 5], [9.0, 7.0, 5.0, 3.0, 1.0])
    assert trend.rho == pytest.approx(-1.0)
    assert trend.p_decreasing < 1e-6 < 0.5 < trend.p_increasing


def test_a_constant_series_has_no_trend() -> None:
    trend = rank_trend([1, 2, 3], [4.0, 4.0, 4.0])
    assert math.isnan(trend.rho) and math.isnan(trend.p_increasing)


def test_a_rank_trend_needs_three_pairs_of_one_length() -> None:
    with pytest.raises(ValueError, match="at least 3 pairs"):
        rank_trend([1, 2], [1, 2])
    with pytest.raises(ValueError, match="one length"):
        rank_trend([1, 2, 3], [1, 2])
