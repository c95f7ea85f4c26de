"""Case (Eq. 3), make_problem, and the temporary memories OwnTCB / OthersTCB (Eq. 5)."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from d2cbrl.cbr import Case, OthersTCB, OwnTCB, loop_erased, make_problem

A, B, C, D = b"A", b"B", b"C", b"D"


# ---------------------------------------------------------------- Case and make_problem


def test_case_is_frozen_and_converts_numpy_scalars() -> None:
    case = Case(b"p", np.int64(2), np.float32(0.5), np.int32(3), np.int64(1), np.uint8(7))
    assert (case.action, case.trust, case.steps_to_go, case.source, case.episode) == (
        2,
        0.5,
        3,
        1,
        7,
    )
    assert all(type(v) is int for v in (case.action, case.steps_to_go, case.source, case.episode))
    assert type(case.trust) is float
    with pytest.raises(dataclasses.FrozenInstanceError):
        case.trust = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("problem", bytearray(b"p")),  # mutable: could change after sharing
        ("problem", b""),
        ("action", -1),
        ("action", 1.0),
        ("action", True),
        ("trust", 1.5),
        ("trust", float("nan")),
        ("steps_to_go", 0),
        ("source", -1),
        ("episode", -2),
    ],
)
def test_case_rejects_bad_fields(field: str, value: object) -> None:
    fields = {"problem": b"p", "action": 0, "trust": 0.5, "steps_to_go": 1, "source": 0}
    fields["episode"] = 0
    fields[field] = value
    with pytest.raises(ValueError, match=field):
        Case(**fields)  # type: ignore[arg-type]


def test_make_problem_view_and_position_bytes() -> None:
    view = np.zeros((4, 3, 3), dtype=np.uint8)
    view[1, 2, 0] = 1
    problem = make_problem(view)
    assert problem == view.tobytes() and len(problem) == 36
    with_position = make_problem(view, np.array([4, 27]))
    assert len(with_position) == 36 + 16
    assert with_position[:36] == problem
    np.testing.assert_array_equal(np.frombuffer(with_position[36:], dtype="<i8"), [4, 27])
    # A non-contiguous view gives the same bytes as its contiguous copy.
    assert make_problem(np.ascontiguousarray(view.transpose(0, 2, 1)).transpose(0, 2, 1)) == problem


@pytest.mark.parametrize(
    ("view", "position", "match"),
    [
        (np.zeros((4, 3, 3), dtype=np.float32), None, "view"),
        (np.zeros((4, 3, 5), dtype=np.uint8), None, "view"),
        (np.zeros((9,), dtype=np.uint8), None, "view"),
        (np.zeros((4, 3, 3), dtype=np.uint8), np.array([1.0, 2.0]), "position"),
        (np.zeros((4, 3, 3), dtype=np.uint8), np.array([1, 2, 3]), "position"),
    ],
)
def test_make_problem_rejects_bad_input(
    view: np.ndarray, position: np.ndarray | None, match: str
) -> None:
    with pytest.raises(ValueError, match=match):
        make_problem(view, position)


# ---------------------------------------------------------------- OwnTCB


def test_loop_erasure_keeps_last_action_of_revisited_state() -> None:
    tcb = OwnTCB()
    for problem, action in [(A, 0), (B, 1), (C, 2), (B, 3)]:
        tcb.add(problem, action)
    assert tcb.pairs() == [(A, 0), (B, 3)]
    assert len(tcb) == 2 and B in tcb and C not in tcb
    # C was erased with the loop: visiting it again appends it, nothing is cut.
    tcb.add(C, 1)
    assert tcb.pairs() == [(A, 0), (B, 3), (C, 1)]


def test_loop_erasure_back_to_the_start() -> None:
    tcb = OwnTCB()
    for problem, action in [(A, 0), (B, 1), (C, 2), (A, 3), (D, 1)]:
        tcb.add(problem, action)
    assert tcb.pairs() == [(A, 3), (D, 1)]


def test_staying_put_twice_keeps_one_pair_with_the_last_action() -> None:
    tcb = OwnTCB()
    tcb.add(A, 2)  # bumped into an obstacle: same view next step
    tcb.add(A, 2)
    tcb.add(A, 1)
    tcb.add(B, 0)
    assert tcb.pairs() == [(A, 1), (B, 0)]


def test_to_cases_steps_to_go_count_down_to_one() -> None:
    tcb = OwnTCB()
    for problem, action in [(A, 0), (B, 1), (C, 2), (B, 3), (D, 1)]:
        tcb.add(problem, action)
    cases = tcb.to_cases(source=1, episode=7)
    assert [(c.problem, c.action, c.steps_to_go) for c in cases] == [
        (A, 0, 3),
        (B, 3, 2),
        (D, 1, 1),
    ]
    assert all((c.trust, c.source, c.episode) == (0.5, 1, 7) for c in cases)


def test_clear_and_pairs_is_a_copy() -> None:
    tcb = OwnTCB()
    tcb.add(A, 0)
    pairs = tcb.pairs()
    pairs.append((B, 1))
    assert tcb.pairs() == [(A, 0)]
    tcb.clear()
    assert len(tcb) == 0 and tcb.to_cases(source=0, episode=0) == []
    tcb.add(b"a longer problem", 1)  # the problem size is fixed again after a clear
    assert len(tcb) == 1


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([A, B, C, D]), st.integers(0, 3)), max_size=30))
def test_incremental_loop_erasure_matches_reference(pairs: list[tuple[bytes, int]]) -> None:
    tcb = OwnTCB()
    for problem, action in pairs:
        tcb.add(problem, action)
    path = tcb.pairs()
    assert path == loop_erased(pairs)
    problems = [p for p, _ in path]
    assert len(set(problems)) == len(problems)  # each state once
    if pairs:
        assert path[-1] == pairs[-1]  # the path always ends at the latest state
        for problem, action in path:  # ... and every kept state has its last action
            assert action == [a for p, a in pairs if p == problem][-1]


# ---------------------------------------------------------------- OthersTCB


def test_others_tcb_keeps_receipt_order_and_duplicates() -> None:
    first = [Case(A, 0, 0.5, 2, 1, 0), Case(B, 1, 0.5, 1, 1, 0)]
    second = [Case(A, 3, 0.5, 1, 2, 0)]
    tcb = OthersTCB()
    tcb.receive(first)
    tcb.receive(iter(second))
    assert tcb.cases() == [*first, *second]
    assert list(tcb) == [*first, *second] and len(tcb) == 3
    tcb.cases().clear()  # a copy
    assert len(tcb) == 3
    tcb.clear()
    assert len(tcb) == 0 and tcb.cases() == []


def test_loop_erasure_by_state_keeps_distinct_cells_with_identical_views() -> None:
    # Open floor: the cells (0, 0), (0, 1) and (0, 2) all show view A; a wall shows B.
    # Keyed by the view, the second and third A would erase the path back to the first
    # (steps_to_go 2 instead of 4); keyed by the displacement, nothing is a loop.
    tcb = OwnTCB()
    for displacement, (view, action) in zip(
        [(0, 0), (0, 1), (0, 2), (0, 3)], [(A, 3), (A, 3), (A, 3), (B, 1)], strict=True
    ):
        tcb.add(view, action, state=displacement)
    assert tcb.pairs() == [(A, 3), (A, 3), (A, 3), (B, 1)]
    assert [c.steps_to_go for c in tcb.to_cases(source=0, episode=0)] == [4, 3, 2, 1]
    by_view = OwnTCB()
    for view, action in [(A, 3), (A, 3), (A, 3), (B, 1)]:
        by_view.add(view, action)
    assert by_view.pairs() == [(A, 3), (B, 1)]


def test_loop_erasure_by_state_erases_a_real_loop() -> None:
    # (0,0) → (0,1) → (1,1) → (0,1) again: the detour through (1,1) is cut, and the
    # action of the last visit to (0,1) is kept, whatever the views were.
    tcb = OwnTCB()
    for state, view, action in [((0, 0), A, 3), ((0, 1), B, 1), ((1, 1), C, 0), ((0, 1), D, 3)]:
        tcb.add(view, action, state=state)
    assert tcb.pairs() == [(A, 3), (D, 3)]
    assert loop_erased(
        [(A, 3), (B, 1), (C, 0), (D, 3)], states=[(0, 0), (0, 1), (1, 1), (0, 1)]
    ) == [(A, 3), (D, 3)]
