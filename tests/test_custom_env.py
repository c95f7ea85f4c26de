"""An environment of one's own (docs/examples/open_room.py, 2 view channels and 5 actions):
it keeps the protocol, and every learner trains on it, sized by its spaces, deterministically."""

from __future__ import annotations

import numpy as np
import pytest
from open_room import OpenRoom

from d2cbrl.config import TrainConfig
from d2cbrl.env import env_spec, protocol_test
from d2cbrl.learners import make_learner
from d2cbrl.runs import run_streams
from d2cbrl.training import run_episode


def test_the_open_room_keeps_the_protocol() -> None:
    protocol_test(OpenRoom(n_agents=3, size=6), seed=2, episodes=4, steps=40)
    spec = env_spec(OpenRoom())
    assert (spec.view_channels, spec.view_size, spec.n_actions) == (2, 5, 5)


def _train(algo: str, episodes: int = 12) -> tuple[list[dict], object]:
    env = OpenRoom(n_agents=2, size=6, shift_every=4, max_steps=25)
    config = TrainConfig().replace(
        **{
            "algo": algo,
            "seed": 5,
            "env.n_agents": 2,
            "env.view_size": 5,
            "env.shift_every": 4,
            "dqn.batch_size": 8,
            "dqn.learning_starts": 16,
            "dqn.replay_capacity": 500,
        }
    )
    learner = make_learner(config, run_streams(config.seed)[1], spec=env_spec(env))
    rows = []
    for e in range(episodes):
        rows += run_episode(env, learner, e, reset_seed=config.seed if e == 0 else None)
    return rows, learner


@pytest.mark.parametrize("algo", ["idqn", "dqn_sh_cbr", "d2cbrl", "shared_replay"])
def test_every_learner_trains_on_it_deterministically(algo: str) -> None:
    rows, learner = _train(algo)
    again, _ = _train(algo)
    assert rows == again
    assert len(rows) == 24 and {r["layout"] for r in rows} == {0, 1, 2}
    assert all(r["shortest_path"] > 0 for r in rows)
    assert learner.spec.n_actions == 5 and learner.spec.view_channels == 2
    if algo in ("dqn_sh_cbr", "d2cbrl"):  # cases of a 2-channel view were retained
        assert any(r["case_base_size"] > 0 for r in rows)
        assert learner.memory.size(0) > 0
    chosen = np.array([r["n_random"] + r["n_case"] + r["n_dqn"] for r in rows])
    assert (chosen == np.array([r["length"] for r in rows])).all()
