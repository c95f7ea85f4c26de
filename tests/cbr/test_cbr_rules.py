"""The paper's CBR rules as pure functions: Eq. 4 (nearest / exact), Eq. 6, Eq. 7, Retain."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from d2cbrl.cbr import (
    Case,
    bounded_mask,
    exact_case_index,
    merge_temporary,
    nearest_case_index,
    replaces_existing,
    retained_mask,
    revise_trust,
)

DELTAS = {"delta_plus": 0.1, "delta_minus": 0.2, "delta_zero": 0.05}


# ---------------------------------------------------------------- Eq. 6


@pytest.mark.parametrize(
    ("reused", "success", "expected"),
    [
        (True, True, 0.6),  # + δ⁺
        (True, False, 0.3),  # − δ⁻
        (False, True, 0.45),  # − δ⁰
        (False, False, 0.5),  # unchanged
    ],
)
def test_revise_trust_each_branch(reused: bool, success: bool, expected: float) -> None:
    assert revise_trust(0.5, reused=reused, success=success, **DELTAS) == expected


def test_revise_trust_clips_to_unit_interval() -> None:
    assert revise_trust(0.95, reused=True, success=True, **DELTAS) == 1.0
    assert revise_trust(1.0, reused=True, success=True, **DELTAS) == 1.0
    assert revise_trust(0.1, reused=True, success=False, **DELTAS) == 0.0
    assert revise_trust(0.02, reused=False, success=True, **DELTAS) == 0.0
    assert revise_trust(0.0, reused=False, success=True, **DELTAS) == 0.0


def test_revise_trust_lands_on_the_decimal_grid() -> None:
    # δ⁺ = 0.1, δ⁰ = 0.3 (Exp. 2): 0.5 + 0.1 + 0.1 − 0.3 − 0.3 is exactly θ_min = 0.1, but naive
    # float arithmetic gives 0.09999999999999998 and would discard the case.
    deltas = {"delta_plus": 0.1, "delta_minus": 0.1, "delta_zero": 0.3}
    naive = trust = 0.5
    for reused in (True, True, False, False):
        trust = revise_trust(trust, reused=reused, success=True, **deltas)
        naive += 0.1 if reused else -0.3
    assert naive < 0.1
    assert trust == 0.1
    assert retained_mask(np.array([trust]), 0.1).all()


def test_revise_trust_failure_of_unreused_case_is_bit_exact() -> None:
    odd = 1.0 / 3.0  # not on the rounding grid: must come back untouched
    assert revise_trust(odd, reused=False, success=False, **DELTAS) == odd
    assert revise_trust(odd, reused=True, success=False, **DELTAS) == pytest.approx(odd - 0.2)


# ---------------------------------------------------------------- Eq. 7 and Retain rules


def _case(problem: bytes, steps: int, source: int = 0) -> Case:
    return Case(problem, action=0, trust=0.5, steps_to_go=steps, source=source, episode=0)


def test_merge_temporary_is_own_then_others_in_order_with_duplicates() -> None:
    own = [_case(b"a", 2), _case(b"b", 1)]
    others = [_case(b"b", 3, source=1), _case(b"c", 1, source=2)]
    merged = merge_temporary(iter(own), iter(others))
    assert merged == [*own, *others]


def test_replaces_existing_only_when_strictly_shorter() -> None:
    assert replaces_existing(3, 4)
    assert not replaces_existing(4, 4)
    assert not replaces_existing(5, 4)


def test_retained_mask_keeps_trust_at_theta_min() -> None:
    np.testing.assert_array_equal(
        retained_mask(np.array([0.0, 0.0999, 0.1, 0.7]), 0.1), [False, False, True, True]
    )


# ---------------------------------------------------------------- Eq. 4


def _matrix(rows: list[list[int]]) -> tuple[np.ndarray, np.ndarray]:
    matrix = np.array(rows, dtype=np.float32)
    return matrix, (matrix**2).sum(axis=1).astype(np.float32)


def test_bounded_mask_evicts_lowest_trust_then_least_recently_used_then_oldest() -> None:
    trust = np.array([0.5, 0.3, 0.5, 0.5, 0.9, 0.3])
    last_used = np.array([4, 9, 2, 2, 0, 9])
    # Over a cap of 3, three go: the two at 0.3 (rows 1 and 5), then among the 0.5s the least
    # recently used (rows 2 and 3, used in episode 2) the older one, row 2.
    assert bounded_mask(trust, last_used, 3).tolist() == [True, False, False, True, True, False]
    assert bounded_mask(trust, last_used, 6).all() and bounded_mask(trust, last_used, 9).all()
    assert bounded_mask(trust, last_used, 1).tolist() == [False, False, False, False, True, False]


def test_exact_case_index_requires_trust() -> None:
    rows = {b"a": 0, b"b": 1}
    trust = np.array([0.5, 0.05])
    assert exact_case_index(rows, trust, b"a", 0.1) == 0
    assert exact_case_index(rows, trust, b"b", 0.1) is None  # present but untrusted
    assert exact_case_index(rows, trust, b"z", 0.1) is None


def test_nearest_case_index_strict_radius_filter_and_ties() -> None:
    matrix, norms = _matrix(
        [
            [1, 1, 0, 0, 0, 0],  # row 0: 2 cells from the query
            [1, 1, 1, 0, 0, 0],  # row 1: 3 cells
            [0, 0, 0, 1, 1, 0],  # row 2: 2 cells (tie with row 0)
        ]
    )
    trust = np.array([0.5, 0.5, 0.5])
    query = np.zeros(6, dtype=np.float32)
    assert nearest_case_index(matrix, norms, trust, query, 0.1, 1.5) == 0  # tie → earliest
    trust[0] = 0.05
    assert nearest_case_index(matrix, norms, trust, query, 0.1, 1.5) == 2  # row 0 filtered
    trust[2] = 0.0
    assert nearest_case_index(matrix, norms, trust, query, 0.1, 1.5) is None  # 3 cells: √3 > 1.5
    assert nearest_case_index(matrix, norms, trust, query, 0.1, 2.0) == 1  # √3 < 2
    # Distance exactly ε_d is not "< ε_d": √4 = 2 with a 4-cell row.
    matrix4, norms4 = _matrix([[1, 1, 1, 1, 0, 0]])
    assert nearest_case_index(matrix4, norms4, np.array([0.5]), query, 0.1, 2.0) is None
    assert nearest_case_index(matrix4, norms4, np.array([0.5]), query, 0.1, 2.01) == 0


def test_nearest_case_index_ties_go_to_trust_then_age() -> None:
    # Rows 0, 1, 2 are all one cell away from the query; row 1 is the most trusted.
    matrix, norms = _matrix([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 1, 1, 1]])
    query = np.zeros(4, dtype=np.float32)
    trust = np.array([0.5, 0.7, 0.7, 1.0])
    assert nearest_case_index(matrix, norms, trust, query, 0.1, 1.5) == 1  # trust, then older
    assert nearest_case_index(matrix, norms, trust, query, 0.1, 1.5, ties_to_trust=False) == 0
    trust[1] = 0.05  # below θ_min: out of the running, row 2 is now the most trusted
    assert nearest_case_index(matrix, norms, trust, query, 0.1, 1.5) == 2


def test_nearest_case_index_empty_and_all_untrusted() -> None:
    empty = np.zeros((0, 4), dtype=np.float32)
    query = np.zeros(4, dtype=np.float32)
    assert nearest_case_index(empty, np.zeros(0, np.float32), np.zeros(0), query, 0.1, 1.5) is None
    matrix, norms = _matrix([[0, 0, 0, 0]])
    assert nearest_case_index(matrix, norms, np.array([0.0]), query, 0.1, 1.5) is None


def _brute_force_nearest(
    rows: np.ndarray, trust: np.ndarray, query: np.ndarray, theta_min: float, epsilon_d: float
) -> int | None:
    """Eq. 4 read literally: a Python loop with exact integer distances; ties → higher trust,
    then the earliest row."""
    best, best_key = None, (math.inf, 0.0)
    for i, row in enumerate(rows.tolist()):
        if trust[i] < theta_min:
            continue
        distance = math.sqrt(sum((a - b) ** 2 for a, b in zip(row, query.tolist(), strict=True)))
        key = (distance, -float(trust[i]))
        if key < best_key:  # strict: the earliest row wins a full tie
            best, best_key = i, key
    return best if best_key[0] < epsilon_d else None


@settings(max_examples=300, deadline=None)
@given(
    data=st.data(),
    n_cases=st.integers(0, 40),
    size=st.integers(1, 24),
    theta_min=st.sampled_from([0.0, 0.1, 0.5]),
    # Radii whose square is not within rounding of an integer, so that the literal
    # sqrt form and the squared form must agree exactly.
    epsilon_d=st.sampled_from([0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.5]),
)
def test_nearest_case_index_matches_brute_force(
    data: st.DataObject, n_cases: int, size: int, theta_min: float, epsilon_d: float
) -> None:
    cells = st.integers(0, 1)
    rows = data.draw(hnp.arrays(np.uint8, (n_cases, size), elements=cells))
    query = data.draw(hnp.arrays(np.uint8, (size,), elements=cells))
    trust = data.draw(hnp.arrays(np.float64, (n_cases,), elements=st.sampled_from([0.0, 0.1, 0.5])))
    matrix = rows.astype(np.float32)
    norms = (matrix**2).sum(axis=1).astype(np.float32)
    got = nearest_case_index(matrix, norms, trust, query.astype(np.float32), theta_min, epsilon_d)
    assert got == _brute_force_nearest(
        rows.astype(np.int64), trust, query.astype(np.int64), theta_min, epsilon_d
    )
