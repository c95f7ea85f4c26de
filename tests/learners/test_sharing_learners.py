"""The two sharing baselines' rules: shared replay (transitions over the channel) and
parameter sharing (one DQN for all agents)."""

import numpy as np
import pytest
import torch

from d2cbrl import train
from d2cbrl.learners import Learner, make_learner
from d2cbrl.learners.sharing import SharedTransition, episode_message
from d2cbrl.rl import BatchedDQN, Transition
from d2cbrl.rl.shared import SharedDQN, agent_features
from tiny_configs import tiny

N = 3
VIEW = 5


def _learner(algo: str, seed: int = 0, **changes: object) -> Learner:
    config = tiny(algo, **{"env.n_agents": N, **changes})
    return make_learner(config, np.random.SeedSequence(seed))


def _step(step: int, n: int = N, *, coords: bool = False) -> Transition:
    """A step whose every field tells agent and step apart (agent i, step t)."""
    rng = np.random.default_rng(1000 + step)
    positions = np.stack([np.array([step % 8, i]) for i in range(n)]).astype(np.int64)
    return Transition(
        view=rng.integers(0, 2, (n, 4, VIEW, VIEW), dtype=np.uint8),
        position=positions if coords else None,
        action=np.array([(step + i) % 4 for i in range(n)], dtype=np.int64),
        reward=np.array([step + 0.25 * i for i in range(n)], dtype=np.float32),
        next_view=rng.integers(0, 2, (n, 4, VIEW, VIEW), dtype=np.uint8),
        next_position=(positions + 1) % 8 if coords else None,
        terminated=np.array([step == 3 and i == 0 for i in range(n)]),
        from_case=np.zeros(n, dtype=bool),
    )


def _contents(dqn: BatchedDQN, agent: int) -> dict[str, np.ndarray]:
    """The filled rows of ``agent``'s replay, field → array, in storage order."""
    state = dqn.replay.state_dict()
    size = int(state["size"][agent])
    return {k: v[agent, :size].numpy() for k, v in state.items() if k not in ("size", "next_slot")}


def _run_sender_episode(learner: Learner, *, coords: bool = False) -> list[Transition]:
    """Agent 0 acts 4 steps and reaches the target at step 3; agents 1, 2 act alongside."""
    learner.begin_episode(0, np.zeros((N, 2), dtype=np.int64))
    steps = [_step(t, coords=coords) for t in range(4)]
    cells = np.array([[0, 0], [0, 1], [0, 2]])
    for t, transition in enumerate(steps):
        learner.receive(t)
        learner.store(transition, np.ones(N, dtype=bool))
        if t == 3:
            learner.communicate(t, 0, cells)
    return steps


# -- shared replay -------------------------------------------------------------------------


def test_shared_replay_is_idqn_composed_with_a_channel_of_transitions() -> None:
    learner = _learner("shared_replay")
    assert isinstance(learner.dqn, BatchedDQN) and learner.poolable
    assert learner.channel is not None and not learner.memory.uses_cases


@pytest.mark.parametrize("coords", [False, True])
def test_receivers_gain_exactly_the_senders_episode(coords: bool) -> None:
    learner = _learner("shared_replay", **{"env.global_coords": coords})
    assert isinstance(learner.dqn, BatchedDQN)
    steps = _run_sender_episode(learner, coords=coords)
    before = {j: _contents(learner.dqn, j) for j in range(N)}
    assert learner.dqn.replay.sizes().tolist() == [4, 4, 4]
    learner.receive(4)  # Eq. 9: sent at step 3, received at step 4
    assert learner.dqn.replay.sizes().tolist() == [4, 8, 8]
    sender = _contents(learner.dqn, 0)
    for name, array in sender.items():
        assert np.array_equal(array, before[0][name])  # the sender gains nothing
        for j in (1, 2):  # own 4 steps, then the sender's 4, bit for bit as the sender has them
            got = _contents(learner.dqn, j)[name]
            assert np.array_equal(got[:4], before[j][name])
            assert np.array_equal(got[4:], sender[name]), name
    assert np.array_equal(_contents(learner.dqn, 1)["reward"][4:], [s.reward[0] for s in steps])
    sent, received = learner.messages()
    assert sent.tolist() == [1, 0, 0] and received.tolist() == [0, 1, 1]


def test_received_transitions_are_not_forwarded() -> None:
    learner = _learner("shared_replay")
    _run_sender_episode(learner)
    learner.receive(4)
    learner.communicate(4, 1, np.zeros((N, 2)))  # agent 1 now broadcasts its own 4 only
    learner.receive(5)
    assert learner.dqn.replay.sizes().tolist() == [8, 8, 12]


def test_drop_prob_one_adds_nothing() -> None:
    learner = _learner("shared_replay", **{"channel.drop_prob": 1.0})
    _run_sender_episode(learner)
    learner.receive(4)
    learner.end_episode([True, False, False])
    assert learner.dqn.replay.sizes().tolist() == [4, 4, 4]


def test_the_budget_keeps_the_last_transitions() -> None:
    learner = _learner("shared_replay", **{"channel.case_budget": 2})
    assert isinstance(learner.dqn, BatchedDQN)
    _run_sender_episode(learner)
    learner.receive(4)
    assert learner.dqn.replay.sizes().tolist() == [4, 6, 6]
    for name, array in _contents(learner.dqn, 0).items():
        assert np.array_equal(_contents(learner.dqn, 1)[name][4:], array[2:]), name


def test_delay_and_range_apply_to_transitions() -> None:
    learner = _learner("shared_replay", **{"channel.delay": 2, "channel.range_limit": 1.5})
    _run_sender_episode(learner)  # cells: agent 1 at distance 1, agent 2 at distance 2
    for step in (4, 5):
        learner.receive(step)
        assert learner.dqn.replay.sizes().tolist() == [4, 4, 4]
    learner.receive(6)
    assert learner.dqn.replay.sizes().tolist() == [4, 8, 4]


@pytest.mark.parametrize(("rule", "sizes"), [("deliver", [4, 8, 8]), ("drop", [4, 4, 4])])
def test_in_flight_at_end_follows_the_channel(rule: str, sizes: list[int]) -> None:
    learner = _learner("shared_replay", **{"channel.in_flight_at_end": rule})
    _run_sender_episode(learner)
    learner.end_episode([True, False, False])  # the message of step 3 is still in flight
    assert learner.dqn.replay.sizes().tolist() == sizes


def test_each_episode_sends_only_its_own_transitions() -> None:
    learner = _learner("shared_replay")
    _run_sender_episode(learner)
    learner.end_episode([True, False, False])
    _run_sender_episode(learner)  # a new episode: 4 more own steps each
    learner.end_episode([True, False, False])
    assert learner.dqn.replay.sizes().tolist() == [8, 16, 16]


def test_episode_message_ranks_by_steps_to_the_end() -> None:
    row = SharedTransition(
        np.zeros((4, 5, 5), np.uint8), None, 0, 0.0, np.zeros((4, 5, 5), np.uint8),
        None, False, False, 0,
    )  # fmt: skip
    assert [t.steps_to_go for t in episode_message([row] * 3)] == [3, 2, 1]


def test_shared_replay_with_every_message_dropped_is_idqn() -> None:
    """The channel's draws use their own stream: with nothing delivered the run is IDQN's;
    with messages delivered it is not."""
    idqn = train(tiny("idqn", episodes=8)).episodes
    dropped = train(tiny("shared_replay", episodes=8, **{"channel.drop_prob": 1.0})).episodes
    sent = sum(int(r["messages_sent"]) for r in dropped)
    assert sent > 0  # agents did succeed and broadcast
    for a, b in zip(idqn, dropped, strict=True):
        assert {k: v for k, v in a.items() if k != "messages_sent"} == {
            k: v for k, v in b.items() if k != "messages_sent"
        }
    shared = train(tiny("shared_replay", episodes=8)).episodes
    assert sum(int(r["messages_received"]) for r in shared) > 0
    assert [r["return"] for r in shared] != [r["return"] for r in idqn]


# -- parameter sharing --------------------------------------------------------------------


def test_param_sharing_has_one_network_and_is_not_poolable() -> None:
    learner = _learner("param_sharing")
    assert isinstance(learner.dqn, SharedDQN) and not learner.poolable
    assert learner.dqn.online.n_agents == 1  # one set of weights
    assert learner.channel is None and not learner.memory.uses_cases


@pytest.mark.parametrize("coords", [False, True])
def test_identical_views_get_identical_actions_without_ids(coords: bool) -> None:
    views = np.random.default_rng(0).integers(0, 2, (1, 4, VIEW, VIEW), dtype=np.uint8)
    positions = np.full((N, 2), 3, dtype=np.int64) if coords else None
    for seed in range(5):  # several different networks
        learner = _learner("param_sharing", seed=seed, **{"env.global_coords": coords})
        actions = learner.dqn.greedy_actions(np.repeat(views, N, axis=0), positions)
        assert len(set(actions.tolist())) == 1


def test_the_agent_id_tells_identical_views_apart() -> None:
    learner = _learner("param_sharing", agent_id=True)
    assert isinstance(learner.dqn, SharedDQN)
    views = np.repeat(np.ones((1, 4, VIEW, VIEW), dtype=np.uint8), N, axis=0)
    features = agent_features(None, (7, 7), N, agent_id=True)
    assert features is not None and np.array_equal(features, np.eye(N, dtype=np.float32))
    q = learner.dqn.online(
        torch.tensor(views, dtype=torch.float32).unsqueeze(0),
        torch.from_numpy(features).unsqueeze(0),
    )[0]
    assert not torch.equal(q[0], q[1]) and not torch.equal(q[1], q[2])
    coords = agent_features(np.array([[0, 7], [7, 0], [0, 0]]), (7, 7), N, agent_id=True)
    assert coords is not None and coords.shape == (N, 2 + N)
    assert np.array_equal(coords[:, :2], [[0, 1], [1, 0], [0, 0]])


def test_agent_id_is_for_param_sharing_only() -> None:
    with pytest.raises(ValueError, match="agent_id"):
        tiny("idqn", agent_id=True)


def test_one_replay_receives_every_agents_transitions_in_agent_order() -> None:
    learner = _learner("param_sharing")
    assert isinstance(learner.dqn, SharedDQN)
    steps = [_step(t) for t in range(3)]
    masks = [np.array([True, True, True]), np.array([True, False, True]), np.array([False] * 3)]
    for transition, mask in zip(steps, masks, strict=True):
        learner.store(transition, mask)
    stored = _contents(learner.dqn.inner, 0)
    expected = [(t, i) for t, mask in enumerate(masks) for i in np.flatnonzero(mask)]
    assert len(stored["reward"]) == len(expected) == 5
    for row, (t, i) in enumerate(expected):
        assert stored["reward"][row] == steps[t].reward[i]
        assert np.array_equal(stored["view"][row], steps[t].view[i])
        assert stored["action"][row] == steps[t].action[i]


def test_shared_replay_and_learning_start_are_scaled_to_the_team() -> None:
    config = tiny("param_sharing", **{"env.n_agents": N})
    learner = make_learner(config, np.random.SeedSequence(0))
    assert isinstance(learner.dqn, SharedDQN)
    assert learner.dqn.config.replay_capacity == N * config.dqn.replay_capacity
    assert learner.dqn.config.learning_starts == N * config.dqn.learning_starts
    assert learner.dqn.config.batch_size == config.dqn.batch_size


def test_one_update_per_step_trains_the_one_network_on_every_agents_samples() -> None:
    learner = _learner("param_sharing")
    dqn = learner.dqn
    assert isinstance(dqn, SharedDQN)
    for t in range(16):  # 16 learning starts × 3 agents = 16 steps of all three
        assert not dqn.ready() and dqn.n_updates == 0
        learner.store(_step(t), np.ones(N, dtype=bool))
        learner.update()
    assert dqn.n_updates == 1  # one gradient step for the team's step, not one per agent
    # The minibatch the next update draws: replay rows t·N + i are agent i's.
    draw = np.random.default_rng()
    draw.bit_generator.state = dqn.inner._rng.bit_generator.state
    rows = draw.integers(0, dqn.inner.replay.sizes()[:, None], size=(1, dqn.config.batch_size))
    assert set((rows[0] % N).tolist()) == set(range(N))  # samples of every agent
    before = {k: v.clone() for k, v in dqn.online.state_dict().items()}
    learner.update()
    assert dqn.n_updates == 2
    after = dqn.online.state_dict()
    assert all(not torch.equal(before[k], after[k]) for k in before)


def test_param_sharing_checkpoint_round_trip() -> None:
    learner = _learner("param_sharing", agent_id=True)
    for t in range(20):
        learner.store(_step(t), np.ones(N, dtype=bool))
        learner.update()
    state = learner.state_dict()
    other = _learner("param_sharing", seed=9, agent_id=True)
    other.load_state_dict(state)
    assert isinstance(other.dqn, SharedDQN)
    for k, v in learner.dqn.online.state_dict().items():
        assert torch.equal(v, other.dqn.online.state_dict()[k])
    with pytest.raises(ValueError, match="agent_id"):
        _learner("param_sharing").load_state_dict(state)
