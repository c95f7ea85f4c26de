"""The distrust-on-collision rule (``cbr.on_collision = "distrust"``, beyond the paper): Revise
counts a collided case as reused in a failed episode, and Retrieve (Eq. 4, both modes) never
returns a barred case."""

from __future__ import annotations

import numpy as np
import pytest

from d2cbrl.cbr import Case, CaseBase
from d2cbrl.cbr.rules import exact_case_index, nearest_case_index, revise_trust_after_collision
from d2cbrl.config import CBRConfig

# Distinct δ's, so that each branch of Eq. 6 shows which one it took.
DELTAS = {"delta_plus": 0.2, "delta_minus": 0.3, "delta_zero": 0.05}


@pytest.mark.parametrize(
    ("reused", "success", "collided", "expected"),
    [
        (True, True, False, 0.7),  # Eq. 6: +δ⁺
        (True, False, False, 0.2),  # −δ⁻
        (False, True, False, 0.45),  # −δ⁰
        (False, False, False, 0.5),  # unchanged
        (True, True, True, 0.2),  # collided: −δ⁻ although the agent succeeded
        (True, False, True, 0.2),  # collided in a failed episode: −δ⁻ once, not twice
    ],
)
def test_a_collided_case_is_revised_as_reused_in_a_failed_episode(
    reused: bool, success: bool, collided: bool, expected: float
) -> None:
    trust = revise_trust_after_collision(
        0.5, reused=reused, success=success, collided=collided, **DELTAS
    )
    assert trust == pytest.approx(expected, abs=1e-12)


def test_exact_retrieval_returns_none_for_a_barred_hit() -> None:
    rows = {b"a": 0, b"b": 1}
    trust = np.array([0.5, 0.5])
    assert exact_case_index(rows, trust, b"a", 0.1) == 0
    assert exact_case_index(rows, trust, b"a", 0.1, barred={0}) is None
    assert exact_case_index(rows, trust, b"b", 0.1, barred={0}) == 1


def test_nearest_retrieval_falls_through_to_the_nearest_case_not_barred() -> None:
    matrix = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 1]], dtype=np.float32)  # distances 0, 1, √2
    sq_norms = (matrix**2).sum(axis=1)
    trust = np.full(3, 0.5)
    query = np.zeros(3, dtype=np.float32)

    def nearest(barred: list[int]) -> int | None:
        return nearest_case_index(matrix, sq_norms, trust, query, 0.1, 1.5, barred=barred)

    assert nearest([]) == 0
    assert nearest([0]) == 1
    assert nearest([0, 1]) == 2  # √2 < ε_d = 1.5
    assert nearest([0, 1, 2]) is None


def _case(problem: bytes, action: int) -> Case:
    return Case(problem=problem, action=action, trust=0.5, steps_to_go=1, source=0, episode=0)


@pytest.mark.parametrize("exact", [True, False])
def test_case_base_retrieval_honours_the_bar_in_both_modes(exact: bool) -> None:
    base = CaseBase(3, exact=exact, config=CBRConfig(**DELTAS))
    near = bytes([1, 0, 0])  # at distance 1 from the query
    base.retain([_case(bytes(3), 0), _case(near, 1)])
    assert base.retrieve(bytes(3)).action == 0  # type: ignore[union-attr]
    barred = base.retrieve(bytes(3), barred={bytes(3)})
    # Exact mode: only the problem itself matches, so nothing; nearest: the next case.
    assert (barred is None) if exact else (barred is not None and barred.action == 1)
    assert base.retrieve(bytes(3), barred={bytes([9, 9, 9])}).action == 0  # type: ignore[union-attr]


def test_case_base_revise_distrusts_only_the_collided_cases() -> None:
    base = CaseBase(1, exact=True, config=CBRConfig(**DELTAS))
    base.retain([_case(b"a", 0), _case(b"b", 1), _case(b"c", 2)])
    base.revise({b"a", b"b"}, True, episode=1, collided={b"b"})
    trust = {case.problem: case.trust for case in base.cases()}
    assert trust == pytest.approx({b"a": 0.7, b"b": 0.2, b"c": 0.45})
