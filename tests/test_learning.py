"""Learning works: D²CBRL-DQN reaches a high success rate fast, and faster than IDQN.

A small fixed configuration (8×8 grid, 4 obstacles, one layout, 5×5 view, no coordinates); a
broken DQN, broken case reuse or broken retention makes one of these assertions fail.
"""

from pathlib import Path

import numpy as np
import pytest

from d2cbrl import train
from d2cbrl.runs import load_learner, run_streams
from d2cbrl.training import make_env, run_episode
from tiny_configs import tiny

WINDOW, THRESHOLD, EPISODES = 10, 0.8, 60


def _config(algo: str, seed: int):
    return tiny(
        algo,
        episodes=EPISODES,
        seed=seed,
        **{
            "env.shift_every": 1000,  # one layout
            "env.max_steps": 50,
            "dqn.learning_starts": 200,
            "dqn.replay_capacity": 5000,
            "dqn.batch_size": 32,
            "dqn.target_update_every": 100,
        },
    )


def episodes_to_reach(rows, window: int = WINDOW, threshold: float = THRESHOLD) -> int | None:
    """First episode count after which the team's rolling success rate is ≥ threshold."""
    episodes = sorted({r["episode"] for r in rows})
    team = np.array([np.mean([r["success"] for r in rows if r["episode"] == e]) for e in episodes])
    for end in range(window, len(team) + 1):
        if team[end - window : end].mean() >= threshold:
            return end
    return None


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 2])
def test_d2cbrl_learns_fast_and_faster_than_idqn(seed: int, tmp_path: Path) -> None:
    d2cbrl = train(_config("d2cbrl", seed)).episodes
    idqn_run = train(_config("idqn", seed), out_dir=tmp_path)
    idqn = idqn_run.episodes
    reached = episodes_to_reach(d2cbrl)
    assert reached is not None and reached <= 25, reached
    late = [r["success"] for r in d2cbrl if r["episode"] >= EPISODES - 20]
    assert np.mean(late) >= 0.85
    assert sum(r["n_case"] for r in d2cbrl) > 0  # the cases were actually used
    baseline = episodes_to_reach(idqn)
    # The DQN learns by itself (no cases): IDQN gets there too, only later ...
    assert baseline is not None and baseline > reached, (reached, baseline)
    # ... and its greedy policy alone (ε1 = ε2 = 0, no learning) solves the layout.
    config, learner = load_learner(idqn_run.run_dir)  # type: ignore[arg-type]
    env = make_env(config)
    rows = run_episode(env, learner, EPISODES, learn=False, reset_seed=run_streams(seed)[0])
    assert all(r["success"] == 1 and r["n_dqn"] == r["length"] for r in rows), rows
