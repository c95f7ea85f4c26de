"""Per-agent ring buffers: wrap-around, masks, sampling from the filled part only, no aliasing."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from d2cbrl.rl import BatchedReplay, ReplayBatch, Transition

F = 5


def _step(n: int, marker: float, position_dim: int = 0) -> Transition:
    """A transition whose every field encodes ``marker`` (to check which one was sampled)."""
    m = int(marker)
    return Transition(
        view=np.full((n, 4, F, F), m % 2, dtype=np.uint8),
        position=np.full((n, position_dim), marker, np.float32) if position_dim else None,
        action=np.full(n, m % 4),
        reward=np.full(n, marker, np.float32),
        next_view=np.full((n, 4, F, F), (m + 1) % 2, dtype=np.uint8),
        next_position=np.full((n, position_dim), -marker, np.float32) if position_dim else None,
        terminated=np.full(n, m % 3 == 0),
        from_case=np.full(n, m % 5 == 0),
    )


def _add(replay: BatchedReplay, mask: list[bool], marker: float, position_dim: int = 0) -> None:
    replay.add(_step(len(mask), marker, position_dim), np.array(mask))


def test_ring_buffer_wraps_and_keeps_the_newest_transitions() -> None:
    replay = BatchedReplay(1, 3, (4, F, F))
    for marker in range(5):
        _add(replay, [True], marker)
    assert replay.sizes().tolist() == [3]
    batch = replay.sample(300, np.random.default_rng(0))
    assert set(batch.reward[0].tolist()) == {2.0, 3.0, 4.0}  # 0 and 1 were overwritten


def test_masks_store_only_for_selected_agents() -> None:
    replay = BatchedReplay(3, 10, (4, F, F))
    _add(replay, [True, False, True], 1)
    assert replay.sizes().tolist() == [1, 0, 1]
    _add(replay, [False, True, False], 2)
    assert replay.sizes().tolist() == [1, 1, 1]
    batch = replay.sample(20, np.random.default_rng(0))
    assert batch.reward[:, 0].tolist() == [1.0, 2.0, 1.0]


def test_sampling_draws_only_from_each_agents_filled_part_uniformly() -> None:
    replay = BatchedReplay(2, 50, (4, F, F))
    for marker in range(2):
        _add(replay, [True, True], marker)
    for marker in range(2, 6):
        _add(replay, [False, True], marker)
    batch = replay.sample(4000, np.random.default_rng(1))
    assert batch.reward.shape == (2, 4000)
    assert set(batch.reward[0].tolist()) == {0.0, 1.0}  # never the empty (zero) slots 2..49
    values, counts = np.unique(batch.reward[1].numpy(), return_counts=True)
    assert values.tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert counts.min() > 4000 / 6 * 0.8  # roughly uniform over the six stored


@pytest.mark.parametrize("position_dim", [0, 2])
def test_sampled_fields_belong_to_the_same_transition(position_dim: int) -> None:
    replay = BatchedReplay(2, 20, (4, F, F), position_dim)
    for marker in range(1, 8):
        _add(replay, [True, True], marker, position_dim)
    batch = replay.sample(64, np.random.default_rng(2))
    marker = batch.reward  # (N, B)
    m = marker.long()
    assert batch.view.dtype == torch.uint8 and batch.view.shape == (2, 64, 4, F, F)
    assert torch.equal(batch.view[:, :, 0, 0, 0].long(), m % 2)
    assert torch.equal(batch.next_view[:, :, 0, 0, 0].long(), (m + 1) % 2)
    assert torch.equal(batch.action, m % 4)
    assert torch.equal(batch.terminated, m % 3 == 0)
    assert torch.equal(batch.from_case, m % 5 == 0)
    if position_dim:
        assert batch.position is not None and batch.next_position is not None
        assert torch.equal(batch.position[:, :, 0], marker)
        assert torch.equal(batch.next_position[:, :, 1], -marker)
    else:
        assert batch.position is None and batch.next_position is None


def test_stored_and_sampled_arrays_do_not_alias() -> None:
    replay = BatchedReplay(1, 4, (4, F, F))
    step = _step(1, 3)
    replay.add(step, np.array([True]))
    step.view[:] = 7  # the caller reuses its buffer
    step.reward[:] = -1
    batch = replay.sample(1, np.random.default_rng(0))
    assert batch.view.max().item() == 1 and batch.reward.item() == 3.0
    batch.view.fill_(9)
    batch.reward.fill_(9)
    again = replay.sample(1, np.random.default_rng(0))
    assert again.view.max().item() == 1 and again.reward.item() == 3.0
    state = replay.state_dict()
    for marker in range(4, 8):  # wraps onto slot 0
        _add(replay, [True], marker)
    assert state["reward"].tolist() == [[3.0]] and state["size"].tolist() == [1]


def test_same_rng_state_gives_the_same_batch() -> None:
    replay = BatchedReplay(2, 30, (4, F, F))
    for marker in range(30):
        _add(replay, [True, True], marker)
    a = replay.sample(16, np.random.default_rng(5)).reward
    b = replay.sample(16, np.random.default_rng(5)).reward
    c = replay.sample(16, np.random.default_rng(6)).reward
    assert torch.equal(a, b) and not torch.equal(a, c)
    assert not torch.equal(a[0], a[1])  # agents draw independent indices


def test_state_dict_round_trip_restores_contents_and_pointers() -> None:
    replay = BatchedReplay(2, 3, (4, F, F), 2)
    for marker in range(4):
        _add(replay, [True, marker % 2 == 0], marker, 2)
    restored = BatchedReplay(2, 3, (4, F, F), 2)
    restored.load_state_dict(replay.state_dict())
    assert restored.sizes().tolist() == [3, 2]
    for r in (replay, restored):
        _add(r, [True, True], 9, 2)
    a, b = (r.sample(50, np.random.default_rng(0)) for r in (replay, restored))
    for x, y in zip(a, b, strict=True):
        assert torch.equal(x, y)


def test_transition_has_the_fields_of_replay_batch() -> None:
    assert Transition._fields == ReplayBatch._fields


def test_bad_construction_state_or_empty_sampling_raises_value_error() -> None:
    replay = BatchedReplay(2, 5, (4, F, F), 2)
    _add(replay, [True, True], 1, 2)
    with pytest.raises(ValueError, match="empty"):
        BatchedReplay(2, 5, (4, F, F)).sample(4, np.random.default_rng(0))
    with pytest.raises(ValueError, match="capacity"):
        BatchedReplay(2, 0, (4, F, F))
    state = replay.state_dict()
    state["size"] = torch.tensor([9, 1])
    with pytest.raises(ValueError, match="replay size"):
        replay.load_state_dict(state)
    assert replay.sizes().tolist() == [1, 1]  # a rejected state changes nothing
