"""BatchedDQN: equal to N separately trained DQNs, schedule, determinism, checkpoints, learning."""

from __future__ import annotations

import io
from collections.abc import Callable

import numpy as np
import pytest
import torch

from d2cbrl.config import DQNConfig
from d2cbrl.env import EnvSpec
from d2cbrl.rl import BatchedDQN, Transition, td_target

MakeDQN = Callable[..., BatchedDQN]  # the conftest fixtures
MakeStep = Callable[..., Transition]
BOTH = np.array([True, True])


def _weights(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


def _assert_same(
    a: dict[str, torch.Tensor], b: dict[str, torch.Tensor], atol: float | None = None
) -> None:
    """Exactly equal, or within ``atol`` when given."""
    assert a.keys() == b.keys()
    for name in a:
        if atol is None:
            assert torch.equal(a[name], b[name]), name
        else:
            torch.testing.assert_close(a[name], b[name], atol=atol, rtol=0)


@pytest.mark.parametrize("n_agents", [1, 3])
@pytest.mark.parametrize("global_coords", [False, True])
def test_update_equals_n_separate_dqns(
    make_dqn: MakeDQN, n_agents: int, global_coords: bool
) -> None:
    """Each agent with its own network, plain (non-fused) Adam and its own loss, trained on the
    same minibatches, ends with the same losses and weights as the batched update."""
    gamma, w_cbr, copy_every = 0.9, 2.0, 3
    dqn = make_dqn(
        n_agents, global_coords=global_coords, fill=40, rng_seed=5, target_update_every=copy_every
    )
    online = [dqn.online.agent_module(i) for i in range(n_agents)]
    target = [dqn.target.agent_module(i) for i in range(n_agents)]
    optimizers = [torch.optim.Adam(m.parameters(), lr=dqn.config.lr) for m in online]
    reference_rng = np.random.default_rng(5)  # replays the DQN's minibatch draws

    for step in range(1, 8):
        batch = dqn.replay.sample(dqn.config.batch_size, reference_rng)
        losses = dqn.update()
        for i in range(n_agents):

            def pos(p: torch.Tensor | None, i: int = i) -> torch.Tensor | None:
                return None if p is None else p[i]

            q = online[i](batch.view[i].float(), pos(batch.position))  # (B, 4)
            q_taken = q.gather(1, batch.action[i, :, None]).squeeze(1)
            with torch.no_grad():
                next_max = target[i](batch.next_view[i].float(), pos(batch.next_position)).amax(1)
                y = batch.reward[i] + gamma * (~batch.terminated[i]).float() * next_max
            weight = 1 + batch.from_case[i].float() * (w_cbr - 1)
            loss = (weight * (q_taken - y) ** 2).mean()  # Eq. 10, written out
            optimizers[i].zero_grad()
            loss.backward()
            optimizers[i].step()
            assert losses[i] == pytest.approx(loss.item(), rel=1e-4, abs=1e-5)
            # The gradient itself, not only Adam's (nearly scale-free) step, is agent i's own.
            batched_grad = dqn.online.fc1_weight.grad
            assert batched_grad is not None and online[i].fc1.weight.grad is not None
            torch.testing.assert_close(batched_grad[i].T, online[i].fc1.weight.grad)
            if step % copy_every == 0:
                target[i].load_state_dict(online[i].state_dict())
    # Adam divides by √v: where a gradient is near zero, float noise in it (another summation
    # order) moves a weight by a visible part of one step (lr = 1e-3). 1e-4 is 10 % of a step;
    # a wrong gradient (another agent's, a wrong loss) is off by whole steps on many weights.
    for i in range(n_agents):
        _assert_same(_weights(dqn.online.agent_module(i)), _weights(online[i]), atol=1e-4)
        _assert_same(_weights(dqn.target.agent_module(i)), _weights(target[i]), atol=1e-4)


def test_target_is_copied_exactly_every_target_update_every_updates(make_dqn: MakeDQN) -> None:
    dqn = make_dqn(2, fill=30, target_update_every=4)
    initial = _weights(dqn.target)
    for _ in range(3):
        dqn.update()
        _assert_same(_weights(dqn.target), initial)
    dqn.update()  # the 4th
    copied = _weights(dqn.online)
    _assert_same(_weights(dqn.target), copied)
    for _ in range(3):
        dqn.update()
        _assert_same(_weights(dqn.target), copied)
    assert not torch.equal(dqn.online.fc1_weight, copied["fc1_weight"])
    dqn.update()  # the 8th
    _assert_same(_weights(dqn.target), _weights(dqn.online))
    assert dqn.n_updates == 8


def test_td_target_in_update_bootstraps_truncation_and_cuts_termination(
    make_dqn: MakeDQN, make_step: MakeStep
) -> None:
    """With one stored transition per agent, the update's loss is exactly Eq. 10 on it."""
    dqn = make_dqn(2, learning_starts=1, batch_size=4, gamma=0.5)
    step = make_step(np.random.default_rng(0), 2)._replace(
        terminated=np.array([False, True]),  # agent 0: truncated or mid-episode
        from_case=np.array([True, False]),
    )
    dqn.store(step, BOTH)
    views = torch.from_numpy(step.view).float()[:, None]
    next_views = torch.from_numpy(step.next_view).float()[:, None]
    with torch.no_grad():
        q = dqn.online(views, None)[:, 0]  # (N, 4)
        next_max = dqn.target(next_views, None)[:, 0].amax(1)
    q_taken = q[torch.arange(2), torch.from_numpy(step.action)]
    y = torch.from_numpy(step.reward) + torch.tensor([0.5, 0.0]) * next_max
    expected = torch.tensor([2.0, 1.0]) * (q_taken - y) ** 2
    np.testing.assert_allclose(dqn.update(), expected.numpy(), rtol=1e-5)
    y_fn = td_target(torch.from_numpy(step.reward), next_max, torch.tensor([False, True]), 0.5)
    torch.testing.assert_close(y_fn, y)


def test_case_samples_weigh_w_cbr_in_the_update(make_dqn: MakeDQN, make_step: MakeStep) -> None:
    losses = []
    for from_case in (False, True):
        dqn = make_dqn(2, learning_starts=10, w_cbr=3.0)
        data = np.random.default_rng(1)
        for _ in range(10):
            dqn.store(make_step(data, 2)._replace(from_case=np.full(2, from_case)), BOTH)
        losses.append(dqn.update())
    np.testing.assert_allclose(losses[1], 3.0 * losses[0], rtol=1e-5)


def test_learning_starts_only_when_every_agent_has_enough(
    make_dqn: MakeDQN, make_step: MakeStep
) -> None:
    dqn = make_dqn(2, learning_starts=5)
    data = np.random.default_rng(0)
    for _ in range(6):
        dqn.store(make_step(data, 2), np.array([True, False]))
    assert not dqn.ready()
    with pytest.raises(RuntimeError, match="ready"):
        dqn.update()
    for _ in range(4):
        dqn.store(make_step(data, 2), np.array([False, True]))
    assert not dqn.ready()
    dqn.store(make_step(data, 2), np.array([False, True]))
    assert dqn.ready()
    assert dqn.update().shape == (2,)
    assert dqn.n_updates == 1


def test_same_seeds_same_weights_different_seeds_differ(make_dqn: MakeDQN) -> None:
    def trained(seed: int, rng_seed: int) -> dict[str, torch.Tensor]:
        dqn = make_dqn(2, global_coords=True, fill=30, seed=seed, rng_seed=rng_seed)
        for _ in range(5):
            dqn.update()
        return _weights(dqn.online)

    _assert_same(trained(0, 0), trained(0, 0))
    assert not torch.equal(trained(0, 0)["fc1_weight"], trained(0, 1)["fc1_weight"])  # minibatches
    first = make_dqn(2, seed=0).online.fc1_weight
    assert not torch.equal(first, make_dqn(2, seed=1).online.fc1_weight)  # initialisation


def test_checkpoint_round_trip_continues_bit_identically(
    make_dqn: MakeDQN, make_step: MakeStep
) -> None:
    original = make_dqn(3, global_coords=True, fill=25, target_update_every=4)
    for _ in range(3):
        original.update()
    state = original.state_dict()
    buffer = io.BytesIO()
    torch.save(state, buffer)
    buffer.seek(0)
    loaded = torch.load(buffer, weights_only=True)
    resumed = make_dqn(3, global_coords=True, seed=123, rng_seed=321, target_update_every=4)
    resumed.load_state_dict(loaded)
    assert resumed.n_updates == 3
    data_a, data_b = np.random.default_rng(7), np.random.default_rng(7)
    for _ in range(6):  # crosses the target copy at update 4 and 8
        everyone = np.ones(3, dtype=bool)
        original.store(make_step(data_a, 3, global_coords=True), everyone)
        resumed.store(make_step(data_b, 3, global_coords=True), everyone)
        np.testing.assert_array_equal(original.update(), resumed.update())
    for a, b in ((original.online, resumed.online), (original.target, resumed.target)):
        _assert_same(_weights(a), _weights(b))
    assert torch.equal(state["online"]["fc1_weight"], loaded["online"]["fc1_weight"])
    # state_dict() is a snapshot: training on does not change it
    assert not torch.equal(state["online"]["fc1_weight"], original.online.fc1_weight)
    live_moments = original.optimizer.state_dict()["state"][4]["exp_avg"]
    assert not torch.equal(state["optimizer"]["state"][4]["exp_avg"], live_moments)
    assert state["replay"]["size"].tolist() == [25, 25, 25]


def test_load_state_dict_rejects_mismatches_before_changing_anything(make_dqn: MakeDQN) -> None:
    dqn = make_dqn(2, fill=25)
    before = _weights(dqn.online)
    other = make_dqn(3, fill=25).state_dict()
    with pytest.raises(ValueError, match="n_agents"):
        dqn.load_state_dict(other)
    with pytest.raises(ValueError, match="hyper"):
        dqn.load_state_dict(make_dqn(2, fill=25, lr=0.01).state_dict())
    state = make_dqn(2, fill=25, seed=5).state_dict()
    state["replay"]["size"] = torch.tensor([5, 999])
    with pytest.raises(ValueError, match="size"):
        dqn.load_state_dict(state)
    state = make_dqn(2, fill=25, seed=5).state_dict()
    del state["rng"]
    with pytest.raises(ValueError, match="keys"):
        dqn.load_state_dict(state)
    _assert_same(_weights(dqn.online), before)
    assert dqn.replay.sizes().tolist() == [25, 25]


def test_greedy_actions_are_the_online_argmax_with_ties_to_the_lowest(make_dqn: MakeDQN) -> None:
    dqn = make_dqn(3, global_coords=True, grid_size=12)
    data = np.random.default_rng(0)
    views = (data.random((3, 4, 9, 9)) < 0.3).astype(np.uint8)
    positions = data.integers(0, 12, (3, 2))
    actions = dqn.greedy_actions(views, positions)
    assert actions.dtype == np.int64 and actions.shape == (3,)
    for i in range(3):
        q = dqn.online.agent_module(i)(
            torch.from_numpy(views[i : i + 1]).float(),
            torch.from_numpy(positions[i : i + 1] / 11).float(),
        )
        assert actions[i] == int(q.argmax())
    with torch.no_grad():
        dqn.online.fc2_weight.zero_()
        dqn.online.fc2_bias[:, :, 1:].fill_(1.0)  # actions 1, 2, 3 tie above action 0
    assert dqn.greedy_actions(views, positions).tolist() == [1, 1, 1]


def test_store_ignores_masked_out_rows_and_normalises_positions(
    make_dqn: MakeDQN, make_step: MakeStep
) -> None:
    dqn = make_dqn(2, global_coords=True, grid_size=10)
    step = make_step(np.random.default_rng(0), 2, global_coords=True)
    dqn.store(step._replace(action=np.array([0, 9])), np.array([True, False]))
    assert dqn.replay.sizes().tolist() == [1, 0]  # a masked-out row is ignored
    dqn.store(make_step(np.random.default_rng(1), 2, global_coords=True), np.array([False, True]))
    batch = dqn.replay.sample(3, np.random.default_rng(0))  # agent 0 holds one transition
    assert batch.position is not None and batch.next_position is not None
    np.testing.assert_allclose(batch.position[0, 0].numpy(), step.position[0] / 9)
    np.testing.assert_allclose(batch.next_position[0, 0].numpy(), step.next_position[0] / 9)


def test_takes_the_run_config_and_checkpoints_it_as_plain_numbers(make_dqn: MakeDQN) -> None:
    dqn = make_dqn(2, lr=0.01, batch_size=16)
    assert dqn.config == DQNConfig(lr=0.01, batch_size=16, replay_capacity=200, learning_starts=20)
    hyper = dqn.state_dict()["config"]["hyper"]
    assert hyper["lr"] == 0.01 and type(hyper["lr"]) is float and hyper["batch_size"] == 16


def test_learns_a_one_step_problem() -> None:
    """Each agent is rewarded +1 for one action (agent 0: action 1, agent 1: action 3) in
    every state, and the episode terminates: Q of that action must become the largest."""
    rewarded = np.array([1, 3])
    dqn = BatchedDQN(
        EnvSpec(2, (4, 5, 5), 4, None),
        config=DQNConfig(batch_size=32, replay_capacity=400, learning_starts=400),
        torch_generator=torch.Generator().manual_seed(0),
        rng=np.random.default_rng(0),
    )
    data = np.random.default_rng(1)
    for _ in range(400):
        views = (data.random((2, 4, 5, 5)) < 0.3).astype(np.uint8)
        action = data.integers(0, 4, 2)
        reward = (action == rewarded).astype(np.float32)
        terminated, from_case = np.ones(2, dtype=bool), np.zeros(2, dtype=bool)
        dqn.store(Transition(views, None, action, reward, views, None, terminated, from_case), BOTH)
    first = dqn.update()
    for _ in range(300):
        last = dqn.update()
    assert np.all(last < first / 5)
    test_views = (data.random((50, 2, 4, 5, 5)) < 0.3).astype(np.uint8)
    greedy = np.stack([dqn.greedy_actions(v, None) for v in test_views])  # (50, N)
    assert np.all(greedy == rewarded)


def test_sizes_come_from_the_spec_channels_actions_and_per_axis_positions(
    make_dqn: MakeDQN,
) -> None:
    """A POGEMA-shaped spec: 3 channels, 5 actions, a 6×11 map; positions / (5, 10)."""
    spec = EnvSpec(2, (3, 7, 7), 5, (5, 10))
    dqn = BatchedDQN(
        spec,
        config=DQNConfig(batch_size=4, replay_capacity=50, learning_starts=5),
        torch_generator=torch.Generator().manual_seed(0),
        rng=np.random.default_rng(0),
    )
    assert dqn.online.conv1_weight.shape == (2 * 16, 3, 3, 3)
    assert dqn.online.fc2_weight.shape == (2, 256, 5)
    data = np.random.default_rng(1)
    for _ in range(6):
        views = (data.random((2, 3, 7, 7)) < 0.3).astype(np.uint8)
        cells = np.array([[5, 10], [2, 4]])
        step = Transition(
            views,
            cells,
            data.integers(0, 5, 2),
            np.ones(2, np.float32),
            views,
            cells,
            np.zeros(2, bool),
            np.zeros(2, bool),
        )
        dqn.store(step, BOTH)
    batch = dqn.replay.sample(2, np.random.default_rng(0))
    assert batch.position is not None
    np.testing.assert_array_equal(batch.position[0, 0].numpy(), [1.0, 1.0])
    np.testing.assert_allclose(batch.position[1, 0].numpy(), [2 / 5, 4 / 10])
    assert dqn.update().shape == (2,)
    actions = dqn.greedy_actions((data.random((2, 3, 7, 7)) < 0.3).astype(np.uint8), cells)
    assert actions.shape == (2,) and ((0 <= actions) & (actions < 5)).all()
    with torch.no_grad():
        dqn.online.fc2_bias[:, :, 4].fill_(1e6)  # the fifth action (POGEMA's "right") wins
    assert dqn.greedy_actions(views, cells).tolist() == [4, 4]


def test_checkpoints_from_before_the_sizes_were_stored_still_load(make_dqn: MakeDQN) -> None:
    """They were all ShiftGrid's: 4 channels, 4 actions and a square "grid_size"."""
    saved = make_dqn(2, global_coords=True, grid_size=10, fill=25).state_dict()
    legacy = dict(saved["config"])
    for key in ("view_channels", "n_actions", "position_high"):
        del legacy[key]
    legacy["grid_size"] = 10
    dqn = make_dqn(2, global_coords=True, grid_size=10, seed=7)
    dqn.load_state_dict({**saved, "config": legacy})
    assert torch.equal(dqn.online.fc1_weight, saved["online"]["fc1_weight"])
    legacy["grid_size"] = 12  # positions normalised by 11, not 9: refused
    with pytest.raises(ValueError, match="position_high"):
        make_dqn(2, global_coords=True, grid_size=10).load_state_dict({**saved, "config": legacy})
