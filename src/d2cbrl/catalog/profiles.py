"""The profiles the paper's experiments share, and the paper's learners as axes.

Read a profile as: ``d2cbrl sweep EXP --profile P`` runs ``seeds`` seeds (0 … k−1) of
``TrainConfig()`` with these overrides, over the experiment's axes (with ``axis_values`` where
a profile shrinks an axis). The quick and smoke rows follow :mod:`.paper_experiments`' rules,
which tests/catalog/test_grids.py checks on every row: the paper's number of layouts
(``episodes`` / ``env.shift_every``), ε decay 0.95 ** (100 / episodes per layout), a shorter
horizon, the paper's obstacle density.
"""

from __future__ import annotations

from d2cbrl.catalog.grid import Axis
from d2cbrl.config import CASE_LEARNERS

__all__ = ["CASE_LEARNER_AXIS", "PAPER_LEARNERS", "QUICK_EXP12", "SMOKE_EXP12", "SMOKE_NETWORK"]

# The smoke profile's tiny network workload: a 5×5 view and a small replay.
SMOKE_NETWORK = {
    "env.view_size": 5,
    "dqn.batch_size": 8,
    "dqn.replay_capacity": 500,
    "dqn.learning_starts": 16,
    "dqn.target_update_every": 20,
}

# Experiments 1–2 quick: G = 15 (half the paper's 30) with 5 obstacles (20 × ¼, the paper's
# density), 30 episodes per layout, a 150-step horizon. Smoke: G = 8, 2 episodes per layout.
QUICK_EXP12 = {
    "episodes": 150,
    "env.shift_every": 30,
    "env.grid_size": 15,
    "env.n_obstacles": 5,
    "env.max_steps": 150,
    "exploration.decay": 0.95 ** (100 / 30),
}
SMOKE_EXP12 = {
    "episodes": 10,
    "env.shift_every": 2,
    "env.grid_size": 8,
    "env.n_obstacles": 4,
    "env.max_steps": 30,
    "exploration.decay": 0.95 ** (100 / 2),
    **SMOKE_NETWORK,
}

PAPER_LEARNERS = Axis("algo", "algo", ("idqn", "dqn_sh_cbr", "d2cbrl"))
#: The two learners with a case memory: DQN_Sh(CBR) and D²CBRL-DQN.
CASE_LEARNER_AXIS = Axis("algo", "algo", CASE_LEARNERS)
