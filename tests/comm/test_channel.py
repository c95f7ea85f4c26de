"""Channel: Eq. 8 (broadcast on reaching the target), Eq. 9 (received at t + 1), faults."""

import math

import numpy as np
import pytest

from d2cbrl.cbr import Case, OwnTCB
from d2cbrl.comm import Channel, apply_case_budget, delivery_step, in_range
from d2cbrl.config import ChannelConfig

ORIGIN = np.zeros((3, 2))  # three agents on one cell


def channel(n_agents: int = 3, seed: int = 0, **faults: object) -> Channel[Case]:
    config = ChannelConfig(**faults)  # type: ignore[arg-type]
    return Channel(n_agents, rng=np.random.default_rng(seed), config=config)


def trajectory(n: int = 4, source: int = 0) -> list[Case]:
    """A successful trajectory of ``n`` distinct problems, steps_to_go n … 1."""
    own = OwnTCB()
    for i in range(n):
        own.add(bytes([i, source]), i % 4)
    return own.to_cases(source=source, episode=0)


def test_delivered_at_the_next_step_never_the_same_one() -> None:
    ch = channel()
    cases = trajectory()
    ch.broadcast(5, 0, cases, ORIGIN)
    assert ch.deliver(5) == {}  # not at t
    assert ch.deliver(6) == {1: cases, 2: cases}  # every other agent at t + 1
    assert ch.deliver(7) == {}  # once
    assert delivery_step(5, 0) == 6


def test_delay_postpones_delivery() -> None:
    ch = channel(delay=3)
    ch.broadcast(2, 1, trajectory(), ORIGIN)
    for step in (2, 3, 4, 5):
        assert ch.deliver(step) == {}
    assert sorted(ch.deliver(6)) == [0, 2]  # 2 + 1 + 3
    assert delivery_step(2, 3) == 6


def test_a_skipped_step_still_delivers_overdue_messages() -> None:
    ch = channel()
    ch.broadcast(0, 0, trajectory(), ORIGIN)
    assert sorted(ch.deliver(4)) == [1, 2]
    assert ch.in_flight == 0


def test_messages_to_one_receiver_concatenate_in_send_order() -> None:
    ch = channel()
    first, second = trajectory(2, source=0), trajectory(3, source=2)
    ch.broadcast(3, 0, first, ORIGIN)
    ch.broadcast(3, 2, second, ORIGIN)
    delivered = ch.deliver(4)
    assert delivered == {0: second, 1: first + second, 2: first}
    assert list(delivered) == [0, 1, 2]
    np.testing.assert_array_equal(ch.messages_sent, [1, 0, 1])
    np.testing.assert_array_equal(ch.messages_received, [1, 2, 1])


def test_drop_probability_one_sends_nothing_zero_keeps_rng_untouched() -> None:
    ch = channel(drop_prob=1.0)
    for step in range(10):
        ch.broadcast(step, step % 3, trajectory(), ORIGIN)
    assert all(ch.deliver(step) == {} for step in range(12))
    np.testing.assert_array_equal(ch.messages_received, [0, 0, 0])
    assert ch.messages_sent.sum() == 10  # the sender still sent

    rng = np.random.default_rng(9)
    perfect = Channel(3, rng=rng)
    perfect.broadcast(0, 0, trajectory(), ORIGIN)
    assert rng.random() == np.random.default_rng(9).random()  # no draw was made


def test_drop_probability_statistically_and_independent_per_receiver() -> None:
    ch = channel(n_agents=3, seed=123, drop_prob=0.3)
    n_broadcasts = 4000
    both = 0
    for step in range(n_broadcasts):
        ch.broadcast(step, 0, trajectory(1), ORIGIN)
        both += len(ch.deliver(step + 1)) == 2
    received = ch.messages_received[1:] / n_broadcasts
    # Binomial(4000, 0.7): std ≈ 0.0072 → 5σ ≈ 0.036.
    np.testing.assert_allclose(received, 0.7, atol=0.036)
    assert both / n_broadcasts == pytest.approx(0.49, abs=0.04)  # independent: 0.7²


def test_same_seed_same_drops_different_seed_different_drops() -> None:
    def pattern(seed: int) -> list[list[int]]:
        ch = channel(n_agents=4, seed=seed, drop_prob=0.5)
        out = []
        for step in range(40):
            ch.broadcast(step, step % 4, trajectory(1), np.zeros((4, 2)))
            out.append(sorted(ch.deliver(step + 1)))
        return out

    assert pattern(7) == pattern(7)
    assert pattern(7) != pattern(8)


def test_drop_draws_do_not_depend_on_range() -> None:
    # One uniform per other agent per broadcast, whatever the positions.
    rng_a, rng_b = np.random.default_rng(4), np.random.default_rng(4)
    faults = ChannelConfig(drop_prob=0.5, range_limit=1.0)
    near = Channel(3, rng=rng_a, config=faults)
    far = Channel(3, rng=rng_b, config=faults)
    near.broadcast(0, 0, trajectory(), ORIGIN)
    far.broadcast(0, 0, trajectory(), np.array([[0.0, 0.0], [9.0, 9.0], [9.0, 0.0]]))
    assert far.deliver(1) == {}
    assert rng_a.random() == rng_b.random()


def test_range_limit_is_euclidean_and_inclusive() -> None:
    positions = np.array([[0, 0], [3, 4], [3, 5]])  # distances from agent 0: 5 and √34
    ch = channel(range_limit=5.0)
    ch.broadcast(0, 0, trajectory(), positions)
    assert sorted(ch.deliver(1)) == [1]
    ch.broadcast(1, 2, trajectory(), positions)  # from agent 2: 1 to agent 1, √34 to agent 0
    assert sorted(ch.deliver(2)) == [1]
    np.testing.assert_array_equal(in_range(positions.astype(float), 0, 5.0), [True, True, False])
    np.testing.assert_array_equal(in_range(positions.astype(float), 0, None), [True] * 3)


def test_case_budget_keeps_the_cases_nearest_the_target_in_order() -> None:
    cases = trajectory(6)  # steps_to_go 6, 5, 4, 3, 2, 1
    ch = channel(case_budget=2)
    ch.broadcast(0, 0, cases, ORIGIN)
    delivered = ch.deliver(1)[1]
    assert [c.steps_to_go for c in delivered] == [2, 1]
    assert delivered == cases[-2:]
    shuffled = [cases[5], cases[0], cases[4], cases[3]]  # 1, 6, 2, 3
    assert apply_case_budget(shuffled, 3) == (cases[5], cases[4], cases[3])  # original order
    assert apply_case_budget(shuffled, None) == tuple(shuffled)
    tied = [Case(bytes([i]), 0, 0.5, 2, 0, 0) for i in range(3)]
    assert apply_case_budget(tied, 2) == tuple(tied[:2])  # ties → earlier in the message


def test_clear_loses_in_flight_messages_but_keeps_counters() -> None:
    ch = channel(delay=2)
    ch.broadcast(0, 0, trajectory(), ORIGIN)
    assert ch.in_flight == 2
    ch.clear()
    assert ch.in_flight == 0
    assert all(ch.deliver(step) == {} for step in range(6))
    np.testing.assert_array_equal(ch.messages_sent, [1, 0, 0])
    np.testing.assert_array_equal(ch.messages_received, [0, 0, 0])


def test_counters_reset_and_are_copies() -> None:
    ch = channel()
    ch.broadcast(0, 1, trajectory(), ORIGIN)
    ch.deliver(1)
    sent = ch.messages_sent
    sent[:] = 99  # a copy: the channel's counter is unchanged
    np.testing.assert_array_equal(ch.messages_sent, [0, 1, 0])
    np.testing.assert_array_equal(ch.messages_received, [1, 0, 1])
    assert ch.messages_sent.dtype == np.int64 and ch.messages_received.shape == (3,)
    ch.reset_counters()
    np.testing.assert_array_equal(ch.messages_sent, [0, 0, 0])
    np.testing.assert_array_equal(ch.messages_received, [0, 0, 0])


def test_receivers_get_a_snapshot_independent_of_the_sender() -> None:
    own = OwnTCB()
    for i in range(3):
        own.add(bytes([i]), i)
    cases = own.to_cases(source=0, episode=4)
    expected = [(c.problem, c.action, c.steps_to_go) for c in cases]
    ch = channel(n_agents=3)
    ch.broadcast(10, 0, cases, ORIGIN)
    # The sender moves on: its list and its OwnTCB change after sending.
    cases.clear()
    own.clear()
    own.add(bytes([0]), 3)
    own.add(bytes([7]), 2)
    delivered = ch.deliver(11)
    assert [(c.problem, c.action, c.steps_to_go) for c in delivered[1]] == expected
    delivered[1].clear()  # each receiver's list is its own
    assert [(c.problem, c.action, c.steps_to_go) for c in delivered[2]] == expected


def test_single_agent_sends_to_nobody() -> None:
    ch = channel(n_agents=1)
    ch.broadcast(0, 0, trajectory(), np.zeros((1, 2)))
    assert ch.deliver(1) == {} and ch.messages_sent.tolist() == [1]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"drop_prob": -0.1}, "drop_prob"),
        ({"drop_prob": 1.5}, "drop_prob"),
        ({"drop_prob": math.nan}, "drop_prob"),
        ({"delay": -1}, "delay"),
        ({"delay": 1.5}, "delay"),
        ({"range_limit": 0.0}, "range_limit"),
        ({"range_limit": math.nan}, "range_limit"),
        ({"case_budget": 0}, "case_budget"),
        ({"case_budget": 2.0}, "case_budget"),
        ({"in_flight_at_end": "keep"}, "in_flight_at_end"),
    ],
)
def test_fault_config_rejects_bad_values(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=f"channel.{match}"):
        ChannelConfig(**kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_agents": 0}, "n_agents"),
        ({"rng": np.random.RandomState(0)}, "rng"),
        ({"rng": 0}, "rng"),
        ({"config": {"drop_prob": 0.5}}, "ChannelConfig"),
    ],
)
def test_constructor_rejects_bad_arguments(kwargs: dict[str, object], match: str) -> None:
    arguments: dict[str, object] = {"n_agents": 3, "rng": np.random.default_rng(0), **kwargs}
    n_agents = arguments.pop("n_agents")
    with pytest.raises(ValueError, match=match):
        Channel(n_agents, **arguments)  # type: ignore[arg-type]


def test_flush_delivers_everything_in_flight_whatever_its_delay() -> None:
    ch = channel(delay=20)
    first, second = trajectory(3, source=0), trajectory(2, source=1)
    ch.broadcast(4, 0, first, ORIGIN)
    ch.broadcast(9, 1, second, ORIGIN)
    assert ch.deliver(10) == {}  # both still 20 steps away
    delivered = ch.flush()
    assert delivered == {0: second, 1: first, 2: first + second}
    assert list(delivered) == [0, 1, 2]  # receivers ascending, cases in send order
    assert ch.in_flight == 0 and ch.flush() == {}
    assert ch.messages_received.tolist() == [1, 1, 2]


def test_flush_drops_in_flight_messages_under_the_literal_reading() -> None:
    ch = channel(in_flight_at_end="drop")
    ch.broadcast(4, 0, trajectory(), ORIGIN)
    assert ch.flush() == {}
    assert ch.in_flight == 0 and ch.messages_received.sum() == 0
    assert ch.messages_sent.tolist() == [1, 0, 0]


def test_flush_keeps_drops_and_range_decided_at_send_time() -> None:
    ch = channel(range_limit=1.0)
    ch.broadcast(0, 0, trajectory(), np.array([[0.0, 0.0], [0.0, 1.0], [5.0, 5.0]]))
    assert list(ch.flush()) == [1]  # agent 2 was out of range when the message left


# ---------------------------------------------------------------- each fault alone


def _script(ch: Channel[Case], positions: np.ndarray, steps: int = 60) -> dict:
    """A seeded script of broadcasts (one per step, sender and length drawn), then a flush:
    ``{(step, receiver): cases}`` of everything delivered (flush at step ``steps``)."""
    script = np.random.default_rng(21)
    got: dict[tuple[int, int], list[Case]] = {}
    for step in range(steps):
        for receiver, cases in ch.deliver(step).items():
            got[(step, receiver)] = cases
        if step < steps - 25:  # the last broadcasts arrive by delivery, not by flush
            sender = int(script.integers(0, len(positions)))
            cases = trajectory(int(script.integers(1, 9)), source=sender)
            ch.broadcast(step, sender, cases, positions)
    for receiver, cases in ch.flush().items():
        got[(steps, receiver)] = cases
    return got


POSITIONS = np.array([[0.0, 0.0], [0.0, 3.0], [4.0, 0.0], [9.0, 9.0]])  # 4 agents


def test_each_fault_alone_changes_exactly_what_it_should() -> None:
    perfect = _script(channel(4), POSITIONS)
    assert perfect and all(step < 60 for step, _ in perfect)
    # Dropped: nothing ever arrives, not even at the end of the episode.
    assert _script(channel(4, drop_prob=1.0), POSITIONS) == {}
    # Delayed by d: the same messages, each exactly d steps later.
    for d in (1, 5, 20):
        delayed = _script(channel(4, delay=d), POSITIONS)
        assert delayed == {(step + d, r): cases for (step, r), cases in perfect.items()}
    # Out of range (3 cells, inclusive): a receiver farther from the sender gets nothing.
    ranged = _script(channel(4, range_limit=3.0), POSITIONS)
    expected: dict[tuple[int, int], list[Case]] = {}
    for (step, receiver), cases in perfect.items():
        near = [
            c for c in cases if np.linalg.norm(POSITIONS[c.source] - POSITIONS[receiver]) <= 3.0
        ]
        if near:
            expected[(step, receiver)] = near
    assert ranged == expected and ranged != perfect
    assert all(r != 3 for _, r in ranged)  # agent 3 is out of everyone's range
    # Budget: every message keeps its 3 cases nearest the target; timing and receivers as before.
    budgeted = _script(channel(4, case_budget=3), POSITIONS)
    assert budgeted.keys() == perfect.keys()
    for key, cases in perfect.items():
        assert budgeted[key] == [c for c in cases if c.steps_to_go <= 3]
    assert max(len(c) for c in perfect.values()) > 3  # the budget did bind


def test_faults_are_seeded_and_deterministic() -> None:
    faults = {"drop_prob": 0.5, "delay": 2, "range_limit": 5.0, "case_budget": 4}
    first = _script(channel(4, seed=5, **faults), POSITIONS)
    assert first == _script(channel(4, seed=5, **faults), POSITIONS)
    assert first != _script(channel(4, seed=6, **faults), POSITIONS)
