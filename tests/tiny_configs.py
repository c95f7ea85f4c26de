"""Tiny, fast configurations of every learner, shared by the tests."""

from d2cbrl.config import TrainConfig


def tiny(algo: str = "d2cbrl", **changes: object) -> TrainConfig:
    """A run that takes well under a second: 8×8 grid, 5×5 view, short episodes."""
    base = {
        "algo": algo,
        "episodes": 6,
        "seed": 3,
        "env.grid_size": 8,
        "env.view_size": 5,
        "env.n_obstacles": 4,
        "env.shift_every": 3,
        "env.max_steps": 40,
        "dqn.batch_size": 8,
        "dqn.replay_capacity": 500,
        "dqn.learning_starts": 16,
        "dqn.target_update_every": 20,
    }
    base.update(changes)
    return TrainConfig().replace(**base)
