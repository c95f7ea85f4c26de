"""``dqn.train_frequency``: an update at every k-th environment step (1: Algorithm 1)."""

from __future__ import annotations

import pytest

from d2cbrl.learners import make_learner
from d2cbrl.training import make_env, run_episode, run_streams
from tiny_configs import tiny


def _update_steps(frequency: int, algo: str = "d2cbrl") -> tuple[list[int], list[int]]:
    """(steps at which the DQN stepped, steps at which every replay was ready) over 3 episodes."""
    config = tiny(algo, **{"dqn.train_frequency": frequency})
    env, learner = make_env(config), make_learner(config, run_streams(config.seed)[1])
    updated, ready = [], []
    real_update = learner.dqn.update

    def counted() -> object:
        updated.append(learner.env_steps)
        return real_update()

    learner.dqn.update = counted  # type: ignore[method-assign]
    real_ready = learner.dqn.ready

    def seen_ready() -> bool:
        answer = real_ready()
        if answer and (not ready or ready[-1] != learner.env_steps):
            ready.append(learner.env_steps)
        return answer

    learner.dqn.ready = seen_ready  # type: ignore[method-assign]
    for episode in range(3):
        run_episode(env, learner, episode, reset_seed=config.seed if episode == 0 else None)
    return updated, ready


@pytest.mark.parametrize("algo", ["d2cbrl", "param_sharing"])
def test_updates_come_at_every_kth_step_once_the_replays_are_ready(algo: str) -> None:
    every, ready = _update_steps(1, algo)
    assert every and every == ready  # Algorithm 1: one update per step once ready
    third, ready3 = _update_steps(3, algo)
    first_ready = ready[0]
    assert third == [t for t in range(first_ready, every[-1] + 1) if t % 3 == 0]
    assert ready3[0] <= first_ready + 2


def test_train_frequency_is_validated_and_enters_the_run_id_only_when_set() -> None:
    with pytest.raises(ValueError, match=r"dqn\.train_frequency must be ≥ 1"):
        tiny(**{"dqn.train_frequency": 0})
    assert tiny(**{"dqn.train_frequency": 1}).run_id() == tiny().run_id()
    assert tiny(**{"dqn.train_frequency": 4}).run_id() != tiny().run_id()
