"""CaseBase: Retrieve (Eq. 4), Revise (Eq. 6), Retain (Eq. 7 + filter), checkpoints."""

import io
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from d2cbrl.cbr import ADDED, IGNORED, REPLACED, Case, CaseBase, OwnTCB, merge_temporary
from d2cbrl.config import CBRConfig

SIZE = 8  # bytes per hand-made problem


def cells(*ones: int, size: int = SIZE) -> bytes:
    """A 0/1 problem with ones at the given cells."""
    problem = bytearray(size)
    for i in ones:
        problem[i] = 1
    return bytes(problem)


def case(problem: bytes, action: int = 0, steps: int = 1, *, trust: float = 0.9, source: int = 0,
         episode: int = 0) -> Case:  # fmt: skip
    return Case(problem, action, trust, steps, source, episode)


def nearest_base(**kwargs: float) -> CaseBase:
    return CaseBase(SIZE, exact=False, config=CBRConfig(**kwargs))


def trusts(base: CaseBase) -> dict[bytes, float]:
    return {c.problem: c.trust for c in base.cases()}


# ---------------------------------------------------------------- construction


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"problem_size": 0}, "problem_size"),
        ({"problem_size": 2.0}, "problem_size"),
        ({"exact": 1}, "exact"),
        ({"config": {"theta_min": 0.1}}, "CBRConfig"),
    ],
)
def test_constructor_rejects_bad_parameters(kwargs: dict[str, object], match: str) -> None:
    arguments: dict[str, object] = {"problem_size": SIZE, "exact": False, **kwargs}
    with pytest.raises(ValueError, match=match):
        CaseBase(**arguments)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"theta_min": -0.1}, "theta_min"),
        ({"theta_min": 1.1}, "theta_min"),
        ({"epsilon_d": 0.0}, "epsilon_d"),
        ({"epsilon_d": math.inf}, "epsilon_d"),
        ({"t_init": 1.5}, "t_init"),
        ({"delta_plus": -0.1}, "delta_plus"),
        ({"delta_minus": math.nan}, "delta_minus"),
        ({"delta_zero": -1}, "delta_zero"),
        ({"retrieval_ties": "newest"}, "retrieval_ties"),
    ],
)
def test_config_rejects_bad_parameters(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=f"cbr.{match}"):
        CBRConfig(**kwargs)  # type: ignore[arg-type]


# ---------------------------------------------------------------- Retrieve


def test_exact_retrieval_needs_identical_problem_and_trust() -> None:
    base = CaseBase(SIZE, exact=True)
    base.retain([case(cells(0), action=2, steps=4, source=1, episode=3)])
    found = base.retrieve(cells(0))
    assert found == Case(cells(0), 2, 0.5, 4, 1, 3)  # entered with t_init
    assert base.retrieve(cells(1)) is None  # one differing cell: no match in exact mode
    for _ in range(4):  # 0.5 → 0.1: still retrievable at exactly θ_min
        base.revise([], True)
    assert base.retrieve(cells(0)) is not None
    base.revise([], True)  # 0.0 < θ_min: filtered (and Retain would remove it)
    assert base.retrieve(cells(0)) is None


def test_nearest_retrieval_radius_is_strict() -> None:
    base = nearest_base()
    base.retain([case(cells(0, 1, 2))])
    assert base.retrieve(cells(0, 1, 2)) is not None  # distance 0
    assert base.retrieve(cells(0, 1)) is not None  # 1 cell
    assert base.retrieve(cells(0)) is not None  # 2 cells: √2 < 1.5
    assert base.retrieve(cells()) is None  # 3 cells: √3 > 1.5
    assert base.retrieve(cells(0, 1, 2, 3, 4)) is not None  # 2 cells the other way
    assert base.retrieve(cells(0, 1, 2, 3, 4, 5)) is None


def test_nearest_retrieval_custom_radius() -> None:
    base = nearest_base(epsilon_d=2.0)
    base.retain([case(cells(0, 1, 2, 3))])
    assert base.retrieve(cells(0)) is not None  # 3 cells: √3 < 2
    assert base.retrieve(cells()) is None  # 4 cells: 2 is not < 2
    small = nearest_base(epsilon_d=0.5)
    small.retain([case(cells(0))])
    assert small.retrieve(cells(0)) is not None
    assert small.retrieve(cells()) is None  # 1 cell: 1 > 0.5


def test_nearest_retrieval_picks_the_nearest_and_earliest_on_ties() -> None:
    base = nearest_base()
    base.retain(
        [case(cells(0, 1), action=1), case(cells(2, 3), action=2), case(cells(4), action=3)]
    )
    # Query cells(4, 5): 1 from cells(4); 3 from cells(0, 1) and cells(2, 3).
    assert base.retrieve(cells(4, 5)).action == 3  # type: ignore[union-attr]
    # Query cells(0, 2): √2 from cells(0, 1) and from cells(2, 3) → the earlier one.
    assert base.retrieve(cells(0, 2)).action == 1  # type: ignore[union-attr]
    # An exact hit wins over an earlier case at distance 1.
    base.retain([case(cells(0, 1, 2), action=0)])
    assert base.retrieve(cells(0, 1, 2)).action == 0  # type: ignore[union-attr]


def test_nearest_retrieval_skips_untrusted_cases() -> None:
    base = nearest_base()
    base.retain([case(cells(0), action=1), case(cells(0, 1, 2), action=2)])
    # Query cells(0, 1): both at distance 1, equally trusted → the earlier, cells(0).
    assert base.retrieve(cells(0, 1)).action == 1  # type: ignore[union-attr]
    base.revise([cells(0)], False)  # 0.5 → 0.4
    base.revise([cells(0)], False)  # → 0.3
    base.revise([cells(0)], False)  # → 0.2
    base.revise([cells(0)], False)  # → 0.1 (kept, still retrievable by exact match)
    assert base.retrieve(cells(0)).action == 1  # type: ignore[union-attr]
    # The tie now goes to the more trusted case ("the most reliable case", Section V-A) ...
    assert base.retrieve(cells(0, 1)).action == 2  # type: ignore[union-attr]
    oldest = CaseBase(SIZE, exact=False, config=CBRConfig(retrieval_ties="oldest"))
    oldest.load_state_dict(base.state_dict())
    assert oldest.retrieve(cells(0, 1)).action == 1  # type: ignore[union-attr]  # ... or the older
    base.revise([cells(0)], False)  # → 0.0: below θ_min
    assert base.retrieve(cells(0, 1)).action == 2  # type: ignore[union-attr]
    assert base.retrieve(cells(0)).action == 2  # type: ignore[union-attr]  # untrusted exact hit skipped


def test_retrieval_after_removals_uses_compacted_rows() -> None:
    base = nearest_base()
    problems = [cells(i) for i in range(SIZE)]
    base.retain([case(p, action=i % 4, steps=i + 1) for i, p in enumerate(problems)])
    reused = problems[1::2]
    base.revise(reused, False)  # the odd ones drop to 0.4 …
    for _ in range(4):
        base.revise(reused, False)  # … then to 0.0
    base.retain([])
    assert [c.problem for c in base.cases()] == problems[0::2]  # order preserved
    for kept in problems[0::2]:
        found = base.retrieve(kept)
        assert found is not None and found.problem == kept
    # cells(1) is √2 from every remaining case: the earliest remaining one wins.
    assert base.retrieve(cells(1)).problem == cells(0)  # type: ignore[union-attr]
    # cells(6, 7) is 1 from cells(6), √3 from the others (cells(7) was removed).
    assert base.retrieve(cells(6, 7)).problem == cells(6)  # type: ignore[union-attr]


def test_growth_beyond_initial_capacity_keeps_every_row() -> None:
    size = 24
    rng = np.random.default_rng(5)
    problems = list(
        dict.fromkeys(bytes(r) for r in (rng.random((300, size)) < 0.5).astype(np.uint8))
    )
    base = CaseBase(size, exact=False)
    base.retain([case(p, action=i % 4, steps=i + 1) for i, p in enumerate(problems)])
    assert len(base) == len(problems) > 256
    for i, problem in enumerate(problems):
        assert base.retrieve(problem).steps_to_go == i + 1  # type: ignore[union-attr]
    for i, problem in enumerate(problems[::10]):  # one flipped cell: through the matrix scan
        query = bytearray(problem)
        query[i % size] ^= 1
        assert base.retrieve(bytes(query)) == _reference_retrieve(base, bytes(query))
        assert base.retrieve(bytes(query)) is not None
    # A large state loads into a fresh base (capacity beyond the initial one) and grows on.
    restored = CaseBase(size, exact=False)
    restored.load_state_dict(base.state_dict())
    extra = [case(bytes([1] * size), steps=1), case(bytes([0] * size), steps=1)]
    for b in (base, restored):
        b.retain(extra)
    assert restored.cases() == base.cases()


# ---------------------------------------------------------------- Revise


def test_revise_all_four_branches_on_a_base() -> None:
    base = CaseBase(
        SIZE, exact=True, config=CBRConfig(delta_plus=0.1, delta_minus=0.2, delta_zero=0.05)
    )
    a, b = cells(0), cells(1)
    base.retain([case(a), case(b)])
    base.revise([a], True)
    assert trusts(base) == {a: 0.6, b: 0.45}  # reused & success, not reused & success
    base.revise([a], False)
    assert trusts(base) == {a: 0.4, b: 0.45}  # reused & failure, not reused & failure


def test_revise_clips_at_both_ends() -> None:
    base = CaseBase(SIZE, exact=True, config=CBRConfig(delta_plus=0.3, delta_minus=0.3))
    base.retain([case(cells(0))])
    for _ in range(3):
        base.revise([cells(0)], True)
    assert trusts(base)[cells(0)] == 1.0
    for _ in range(5):
        base.revise([cells(0)], False)
    assert trusts(base)[cells(0)] == 0.0


def test_shared_base_is_revised_once_per_agent_outcome() -> None:
    # DQN_Sh(CBR): two agents succeed; agent 0 reused a, nobody reused b.
    base = CaseBase(SIZE, exact=True)
    a, b = cells(0), cells(1)
    base.retain([case(a), case(b)])
    base.revise({a}, True)  # agent 0
    base.revise(set(), True)  # agent 1
    assert trusts(base)[a] == pytest.approx(0.5 + 0.1 - 0.1)
    assert trusts(base)[b] == pytest.approx(0.5 - 2 * 0.1)  # loses 2·δ⁰
    base.revise(set(), False)  # a third agent failed without reusing: no change
    assert trusts(base)[b] == pytest.approx(0.3)


def test_revise_ignores_problems_no_longer_stored() -> None:
    base = CaseBase(SIZE, exact=True)
    base.retain([case(cells(0))])
    base.revise([cells(5)], True)  # cells(5) is not stored: cells(0) counts as not reused
    assert trusts(base) == {cells(0): 0.4}


# ---------------------------------------------------------------- Retain


def test_retain_inserts_with_t_init_ignoring_candidate_trust() -> None:
    base = CaseBase(SIZE, exact=True, config=CBRConfig(t_init=0.7))
    base.retain([case(cells(0), trust=0.1), case(cells(1), trust=1.0)])
    assert trusts(base) == {cells(0): 0.7, cells(1): 0.7}


def test_retain_replaces_only_with_strictly_shorter_steps() -> None:
    base = CaseBase(SIZE, exact=True)
    base.retain([case(cells(0), action=1, steps=5, source=0, episode=0), case(cells(1), steps=2)])
    base.revise([cells(0)], True)  # trust 0.6, to check the reset
    base.retain([case(cells(0), action=2, steps=5, source=1, episode=1)])  # equal: kept
    base.retain([case(cells(0), action=3, steps=9, source=1, episode=1)])  # longer: kept
    assert base.get(cells(0)) == Case(cells(0), 1, 0.6, 5, 0, 0)
    base.retain([case(cells(0), action=3, steps=4, source=1, episode=2)])  # shorter: replaces
    assert base.get(cells(0)) == Case(cells(0), 3, 0.5, 4, 1, 2)  # trust reset to t_init
    assert [c.problem for c in base.cases()] == [cells(0), cells(1)]  # keeps its place


def test_retain_says_what_it_did_with_each_candidate_in_order() -> None:
    base = CaseBase(SIZE, exact=True)
    assert base.retain([case(cells(0), steps=5), case(cells(1), steps=2)]).tolist() == [
        ADDED,
        ADDED,
    ]
    outcomes = base.retain(
        [
            case(cells(1), steps=2),  # equal steps: not stored
            case(cells(0), steps=6),  # longer: not stored
            case(cells(0), steps=4),  # shorter: replaces
            case(cells(0), steps=4),  # now equal to the one just stored
            case(cells(2), steps=9),  # a new problem
        ]
    )
    assert outcomes.tolist() == [IGNORED, IGNORED, REPLACED, IGNORED, ADDED]
    assert len({IGNORED, ADDED, REPLACED}) == 3 and base.retain([]).tolist() == []


def test_mean_trust_splits_the_cases_by_who_produced_them() -> None:
    config = CBRConfig(t_init=0.5, delta_plus=0.25, delta_zero=0.05)
    base = CaseBase(SIZE, exact=True, config=config)
    assert base.mean_trust(0) == (0.0, 0.0)  # an empty base
    base.retain([case(cells(0), source=0), case(cells(1), source=1), case(cells(2), source=2)])
    base.revise([cells(1)], True)  # agent 1's case: 0.5 → 0.75; the others decay to 0.45
    assert base.mean_trust(0) == pytest.approx((0.45, 0.6))  # others: 0.75 and 0.45
    assert base.mean_trust(1) == pytest.approx((0.75, 0.45))
    assert base.mean_trust(3) == (0.0, pytest.approx(0.55))  # holds none of its own


def test_retain_resolves_duplicates_in_candidate_order() -> None:
    base = CaseBase(SIZE, exact=True)
    own = [case(cells(0), action=1, steps=3), case(cells(1), action=1, steps=2)]
    others = [case(cells(0), action=2, steps=2, source=1), case(cells(1), action=2, steps=2)]
    base.retain(merge_temporary(own, others))
    assert [(c.problem, c.action) for c in base.cases()] == [(cells(0), 2), (cells(1), 1)]


def test_retain_removes_cases_below_theta_min_preserving_order() -> None:
    base = CaseBase(SIZE, exact=True, config=CBRConfig(theta_min=0.3, delta_minus=0.25))
    problems = [cells(i) for i in range(5)]
    base.retain([case(p) for p in problems])
    base.revise([problems[1], problems[3]], False)  # 0.5 → 0.25 < 0.3
    assert len(base) == 5  # Revise alone removes nothing
    base.retain([case(cells(7))])
    assert [c.problem for c in base.cases()] == [problems[0], problems[2], problems[4], cells(7)]
    assert problems[1] not in base and problems[0] in base
    # A removed problem can come back, as the newest case.
    base.retain([case(problems[1], action=3)])
    assert base.cases()[-1].problem == problems[1] and len(base) == 5


def test_retain_with_t_init_below_theta_min_keeps_nothing_new() -> None:
    base = CaseBase(SIZE, exact=True, config=CBRConfig(t_init=0.05, theta_min=0.1))
    base.retain([case(cells(0))])
    assert len(base) == 0


def test_one_episode_end_to_end_with_own_tcb() -> None:
    base = CaseBase(SIZE, exact=False)
    own = OwnTCB()
    for problem, action in [(cells(0), 1), (cells(1), 2), (cells(2), 0), (cells(1), 3)]:
        own.add(problem, action)
    base.revise([], True)
    base.retain(own.to_cases(source=0, episode=0))
    assert [(c.problem, c.action, c.steps_to_go) for c in base.cases()] == [
        (cells(0), 1, 2),
        (cells(1), 3, 1),
    ]


# ---------------------------------------------------------------- against a reference


def _reference_retrieve(base: CaseBase, problem: bytes) -> Case | None:
    """Eq. 4 read literally over ``cases()`` (oldest first), with exact integer arithmetic;
    equal distances go to the more trusted, then the older case."""
    best, best_key = None, (math.inf, 0.0)
    for stored in base.cases():
        if stored.trust < base.theta_min:
            continue
        sq = sum((a - b) ** 2 for a, b in zip(stored.problem, problem, strict=True))
        if (sq, -stored.trust) < best_key:
            best, best_key = stored, (sq, -stored.trust)
    return best if math.sqrt(best_key[0]) < base.epsilon_d else None


_problems = st.lists(st.integers(0, 1), min_size=SIZE, max_size=SIZE).map(bytes)
_operations = st.lists(
    st.one_of(
        st.tuples(st.just("retain"), st.lists(st.tuples(_problems, st.integers(1, 6)), max_size=6)),
        st.tuples(st.just("revise"), st.lists(_problems, max_size=3), st.booleans()),
        st.tuples(st.just("retrieve"), _problems),
    ),
    max_size=25,
)


@settings(max_examples=150, deadline=None)
@given(operations=_operations, epsilon_d=st.sampled_from([1.0, 1.5, 2.5]))
def test_case_base_agrees_with_literal_reference(operations: list[tuple], epsilon_d: float) -> None:
    base = CaseBase(SIZE, exact=False, config=CBRConfig(epsilon_d=epsilon_d, delta_zero=0.2))
    for operation in operations:
        if operation[0] == "retain":
            before = {c.problem: c for c in base.cases()}
            base.retain([case(p, steps=s) for p, s in operation[1]])
            stored = {c.problem: c for c in base.cases()}
            assert len(stored) == len(base)  # one case per problem
            for problem, old in before.items():
                if problem in stored and old.trust >= base.theta_min:
                    assert stored[problem].steps_to_go <= old.steps_to_go
        elif operation[0] == "revise":
            base.revise(operation[1], operation[2])
        else:
            assert base.retrieve(operation[1]) == _reference_retrieve(base, operation[1])
        assert all(c.trust >= 0.0 for c in base.cases())


# ---------------------------------------------------------------- bounded memories


def bounded_base(max_cases: int, *, exact: bool = False, **kwargs: float) -> CaseBase:
    return CaseBase(SIZE, exact=exact, config=CBRConfig(max_cases=max_cases, **kwargs))


def test_bounded_retain_evicts_the_rule_s_victim() -> None:
    """Hand-made: a, b, c retained in episode 0; b reused in episode 1 (failure: its trust
    drops), a reused in episode 2 (success: up), c never. With K = 3 a fourth case d evicts the
    lowest trust, b; then e evicts, among the three at t_init 0.5 (c, d, e), the least
    recently used — c, last used at its retention in episode 0."""
    base = bounded_base(3)
    a, b, c, d, e = (cells(i) for i in range(5))
    base.retain([case(a), case(b), case(c)])
    base.revise([b], False, episode=1)  # b: 0.5 → 0.4, last used 1
    base.revise([a], True, episode=2)  # a: 0.5 → 0.6, last used 2; b and c decay by δ⁰
    assert trusts(base) == {a: 0.6, b: 0.3, c: 0.4}
    assert [base.last_used(p) for p in (a, b, c)] == [2, 1, 0]
    base.retain([case(d, episode=3)])
    assert [k.problem for k in base.cases()] == [a, c, d]  # b, the least trusted, went
    base.revise([], False, episode=4)  # a failure without reuse changes nothing
    base.retain([case(e, episode=4)])
    assert [k.problem for k in base.cases()] == [a, d, e]  # c (0.4) was the lowest now
    # Equal trust: the least recently used goes, whatever the insertion order.
    tied = bounded_base(2)
    tied.retain([case(a), case(b)])
    tied.revise([a], False, episode=5)  # a: 0.4, last used 5; b stays 0.5 (failure, unreused)
    tied.revise([b], False, episode=5)  # b: 0.4, last used 5; a stays
    tied.revise([a], True, episode=6)  # a: 0.5 used 6; b: 0.3 decays
    tied.revise([b], True, episode=7)  # b: 0.4 used 7; a: 0.4 decays
    tied.retain([case(c, episode=7)])  # c enters at 0.5: evicts the older use of 0.4: a
    assert [k.problem for k in tied.cases()] == [b, c]


def test_bounded_base_needs_the_episode_to_revise() -> None:
    with pytest.raises(ValueError, match="episode"):
        bounded_base(3).revise([], True)
    with pytest.raises(ValueError, match="max_cases"):
        CBRConfig(max_cases=0)


@pytest.mark.parametrize("exact", [True, False])
@pytest.mark.parametrize("max_cases", [1, 4, 9])
def test_bounded_memory_stays_within_k_and_consistent(exact: bool, max_cases: int) -> None:
    """A seeded random sequence of Revise / Retain: ≤ K cases after every Retain, and the
    exact-match index and nearest-neighbour matrix agree with the stored cases."""
    rng = np.random.default_rng(11)
    base = bounded_base(max_cases, exact=exact, delta_zero=0.05)
    for episode in range(40):
        problems = [bytes(r) for r in (rng.random((6, SIZE)) < 0.3).astype(np.uint8)]
        stored = [k.problem for k in base.cases()]
        reused = list(rng.choice(len(stored), size=min(2, len(stored)), replace=False))
        success = bool(rng.random() < 0.6)
        base.revise([stored[i] for i in reused], success, episode=episode)
        steps = rng.integers(1, 9, size=len(problems))
        base.retain(
            [case(p, steps=int(s), episode=episode) for p, s in zip(problems, steps, strict=True)]
        )
        assert len(base) <= max_cases
        held = base.cases()
        assert all(base.get(k.problem) == k for k in held)  # the exact-match index
        assert base._rows == {k.problem: row for row, k in enumerate(held)}
        if not exact:
            matrix = base._matrix[: len(base)]  # the incremental matrix
            assert matrix.tolist() == [list(k.problem) for k in held]
            norms = base._sq_norms[: len(base)]
            assert norms.tolist() == [float(sum(x * x for x in k.problem)) for k in held]
            for query in problems:
                assert base.retrieve(query) == _reference_retrieve(base, query)
    assert base.nbytes() == len(base) * (SIZE + 40)


def test_unbounded_base_ignores_the_episode_of_revise() -> None:
    """The default base behaves as before: revising with or without the episode is the same."""
    with_episode, without = nearest_base(), nearest_base()
    for base in (with_episode, without):
        base.retain([case(cells(i), steps=i + 1) for i in range(5)])
    with_episode.revise([cells(1)], True, episode=3)
    without.revise([cells(1)], True)
    assert with_episode.cases() == without.cases()


def test_bounded_state_dict_round_trip_keeps_last_use() -> None:
    base = bounded_base(3)
    base.retain([case(cells(0)), case(cells(1)), case(cells(2))])
    base.revise([cells(0)], True, episode=4)
    state = base.state_dict()
    assert state["last_used"].tolist() == [4, 0, 0] and state["max_cases"] == 3
    restored = bounded_base(3)
    restored.load_state_dict(_through_files(state))
    for b in (base, restored):
        b.revise([cells(1)], True, episode=5)
        b.retain([case(cells(3), episode=5), case(cells(4), episode=5)])
    assert restored.cases() == base.cases()
    assert restored.state_dict()["last_used"].tolist() == base.state_dict()["last_used"].tolist()
    with pytest.raises(ValueError, match="max_cases"):
        nearest_base().load_state_dict(state)  # an unbounded base refuses a bounded state


def test_version_1_state_loads_as_unbounded_last_used_at_retention() -> None:
    state = _used_base(exact=False).state_dict()
    old = {k: v for k, v in state.items() if k not in ("max_cases", "last_used")}
    old["version"] = 1
    restored = nearest_base(delta_zero=0.2)
    restored.load_state_dict(old)
    assert restored.cases() == _used_base(exact=False).cases()
    assert restored.state_dict()["last_used"].tolist() == state["episode"].tolist()


# ---------------------------------------------------------------- state_dict


def _used_base(exact: bool) -> CaseBase:
    rng = np.random.default_rng(0)
    base = CaseBase(SIZE, exact=exact, config=CBRConfig(delta_zero=0.2))
    for episode in range(6):
        problems = [bytes(row) for row in (rng.random((5, SIZE)) < 0.3).astype(np.uint8)]
        actions, steps = rng.integers(0, 4, size=5), rng.integers(1, 9, size=5)
        base.revise(problems[:2], bool(episode % 2))
        base.retain(
            [
                case(p, int(a), int(s), episode=episode)
                for p, a, s in zip(problems, actions, steps, strict=True)
            ]
        )
    return base


def _through_files(state: dict) -> dict:
    """Save as .npz (arrays) + JSON (primitives), as a checkpoint would, and load back."""
    arrays = {k: v for k, v in state.items() if isinstance(v, np.ndarray)}
    primitives = json.loads(json.dumps({k: v for k, v in state.items() if k not in arrays}))
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    buffer.seek(0)
    with np.load(buffer, allow_pickle=False) as loaded:
        return {**primitives, **{k: loaded[k] for k in loaded.files}}


@pytest.mark.parametrize("exact", [True, False])
def test_state_dict_round_trip_gives_identical_behaviour(exact: bool) -> None:
    original = _used_base(exact)
    state = original.state_dict()
    assert all(
        isinstance(v, np.ndarray | int | float | str | bool | type(None)) for v in state.values()
    )
    restored = CaseBase(SIZE, exact=exact, config=CBRConfig(delta_zero=0.2))
    restored.retain([case(cells(0))])  # whatever was there is replaced
    restored.load_state_dict(_through_files(state))
    assert restored.cases() == original.cases()
    rng = np.random.default_rng(1)
    for episode in range(4):  # and they keep behaving the same
        queries = [bytes(row) for row in (rng.random((20, SIZE)) < 0.3).astype(np.uint8)]
        assert [restored.retrieve(q) for q in queries] == [original.retrieve(q) for q in queries]
        for b in (original, restored):
            b.revise(queries[:3], episode % 2 == 0)
            b.retain([case(q, steps=2, episode=10 + episode) for q in queries[3:8]])
        assert restored.cases() == original.cases()
    # The state is a snapshot: the changes above did not alter it.
    again = CaseBase(SIZE, exact=exact, config=CBRConfig(delta_zero=0.2))
    again.load_state_dict(state)
    assert again.cases() == _used_base(exact).cases()


def test_empty_state_dict_round_trip() -> None:
    state = CaseBase(SIZE, exact=False).state_dict()
    assert state["problems"].shape == (0, SIZE)
    restored = CaseBase(SIZE, exact=False)
    restored.load_state_dict(state)
    assert len(restored) == 0 and restored.retrieve(cells(0)) is None


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda s: s.pop("trust"), "missing"),
        (lambda s: s.update(extra=1), "unknown"),
        (lambda s: s.update(version=99), "version"),
        (lambda s: s.update(max_cases=5), "max_cases"),
        (lambda s: s.update(last_used=s["last_used"] - 100), "last_used"),
        (lambda s: s.update(problem_size=SIZE + 1), "problem_size"),
        (lambda s: s.update(exact=True), "exact"),
        (lambda s: s.update(theta_min=0.2), "theta_min"),
        (lambda s: s.update(trust=s["trust"].astype(np.float32)), "trust"),
        (lambda s: s.update(action=s["action"][:-1]), "action"),
        (lambda s: s.update(problems=s["problems"][:, :-1]), "problems"),
        (lambda s: s.update(trust=s["trust"] + 2.0), "trust"),
        (lambda s: s.update(steps_to_go=s["steps_to_go"] * 0), "steps_to_go"),
        (lambda s: s["problems"].__setitem__(1, s["problems"][0]), "repeat"),
        (lambda s: s.update(source=[0] * len(s["source"])), "source"),
    ],
)
def test_load_state_dict_rejects_mismatches_without_changing(change, match: str) -> None:
    state = _used_base(exact=False).state_dict()
    change(state)
    base = nearest_base(delta_zero=0.2)
    base.retain([case(cells(3))])
    before = base.cases()
    with pytest.raises(ValueError, match=match):
        base.load_state_dict(state)
    assert base.cases() == before
    assert base.retrieve(cells(3)) is not None


def test_counts_of_stale_and_others_cases_follow_episode_and_source() -> None:
    base = nearest_base()
    base.retain(
        [
            case(cells(0), episode=2, source=0),
            case(cells(1), episode=5, source=1),
            case(cells(2), episode=9, source=1),
            case(cells(3), episode=9, source=2),
        ]
    )
    assert [base.produced_before(e) for e in (2, 3, 9, 10)] == [0, 1, 2, 4]
    assert [base.produced_by_others(a) for a in (0, 1, 2, 3)] == [3, 2, 3, 4]
    base.revise(set(), True, episode=10)  # δ⁰ decays; the counts follow what is stored
    assert base.produced_before(10) == len(base)
