"""The learners take their sizes from the environment's spaces, not from ShiftGrid's constants."""

from __future__ import annotations

import numpy as np
import pytest

from d2cbrl.cbr import make_problem
from d2cbrl.env import EnvSpec, ShiftGrid, env_spec
from d2cbrl.learners import Branch, make_learner, problem_size, run_env_spec
from d2cbrl.rl import BatchedDQN, Transition
from tiny_configs import tiny

# A POGEMA-shaped world: 3 channels (obstacles, agents, own target), 5 actions (wait + 4 moves).
POGEMA_LIKE = EnvSpec(2, (3, 5, 5), 5, None)


def test_the_default_spec_is_read_from_the_spaces_of_the_configs_environment() -> None:
    config = tiny("d2cbrl", **{"env.global_coords": True, "env.grid_size": 9})
    spec = run_env_spec(config)
    assert spec == env_spec(ShiftGrid(grid_size=9, view_size=5, n_obstacles=4, global_coords=True))
    assert spec == EnvSpec(2, (4, 5, 5), 4, (8, 8))
    assert make_learner(config, np.random.SeedSequence(0)).spec == spec


@pytest.mark.parametrize("algo", ["idqn", "dqn_sh_cbr", "d2cbrl", "shared_replay", "param_sharing"])
def test_every_learner_acts_stores_and_updates_in_a_world_of_other_sizes(algo: str) -> None:
    config = tiny(algo, **{"dqn.learning_starts": 4, "dqn.batch_size": 4})
    learner = make_learner(config, np.random.SeedSequence(1), POGEMA_LIKE)
    dqn = learner.dqn if isinstance(learner.dqn, BatchedDQN) else learner.dqn.inner
    assert dqn.online.conv1_weight.shape[1:] == (3, 3, 3)
    assert dqn.online.fc2_weight.shape[2] == 5
    rng = np.random.default_rng(0)
    seen: set[int] = set()
    learner.begin_episode(0, np.zeros((2, 2), dtype=np.int64))
    for step in range(40):
        views = (rng.random((2, 3, 5, 5)) < 0.3).astype(np.uint8)
        problems = [make_problem(v, None) for v in views]
        choices = learner.select_actions(problems, views, None)
        actions = np.array([c.action for c in choices if c is not None])
        seen.update(actions.tolist())
        learner.reuse(problems, choices, np.zeros((2, 2), dtype=np.int64) + step)
        transition = Transition(
            views,
            None,
            actions,
            np.ones(2, np.float32),
            views,
            None,
            np.zeros(2, bool),
            np.array([c.branch is Branch.CASE for c in choices if c]),
        )
        learner.store(transition, np.ones(2, dtype=bool))
        learner.update()
    assert seen == {0, 1, 2, 3, 4}  # the fifth action is drawn too
    assert dqn.n_updates > 0
    learner.end_episode([True, True])  # Retain: problems of 3·5·5 bytes enter the case bases
    if learner.memory.uses_cases:
        assert learner.team_case_base_size() > 0


def test_case_problems_are_the_views_bytes_plus_coordinates() -> None:
    assert problem_size(POGEMA_LIKE) == 75
    assert problem_size(EnvSpec(2, (4, 9, 9), 4, (29, 29))) == 4 * 81 + 16


def test_a_spec_for_another_team_size_is_refused() -> None:
    with pytest.raises(ValueError, match="n_agents"):
        make_learner(tiny("idqn"), np.random.SeedSequence(0), POGEMA_LIKE._replace(n_agents=3))
