"""Seeds fix runs: same seed → same episodes, layouts independent of actions, exact resume."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from d2cbrl.env import Layout, ShiftGrid
from d2cbrl.env.layouts import LayoutSpec

CONFIG: dict[str, Any] = {
    "grid_size": 8,
    "n_agents": 3,
    "view_size": 5,
    "n_obstacles": 8,
    "shift_every": 2,
    "max_steps": 15,
    "global_coords": True,
}


def assert_observations_equal(a: dict[str, Any], b: dict[str, Any]) -> None:
    assert a.keys() == b.keys()
    for agent in a:
        assert a[agent].keys() == b[agent].keys()
        for key in a[agent]:
            np.testing.assert_array_equal(a[agent][key], b[agent][key])


def test_identical_seeds_give_identical_runs_over_several_layouts() -> None:
    envs = [ShiftGrid(**CONFIG), ShiftGrid(**CONFIG)]
    rngs = [np.random.default_rng(11), np.random.default_rng(11)]
    layouts_seen = []
    for episode in range(7):  # shift_every=2: layouts 0, 1, 2, 3
        kwargs = {"seed": 123} if episode == 0 else {}
        (obs_a, info_a), (obs_b, info_b) = (env.reset(**kwargs) for env in envs)
        assert_observations_equal(obs_a, obs_b)
        assert info_a == info_b
        assert envs[0].layout == envs[1].layout
        assert envs[0].layout_index == envs[1].layout_index == episode // 2
        layouts_seen.append(envs[0].layout)
        while envs[0].agents:
            assert envs[0].agents == envs[1].agents
            actions = [
                {a: int(rng.integers(4)) for a in env.agents}
                for env, rng in zip(envs, rngs, strict=True)
            ]
            out_a, out_b = (env.step(act) for env, act in zip(envs, actions, strict=True))
            assert_observations_equal(out_a[0], out_b[0])
            assert out_a[1:] == out_b[1:]  # rewards, terminations, truncations, infos
        assert envs[1].agents == []
    distinct = [layout for i, layout in enumerate(layouts_seen) if layout not in layouts_seen[:i]]
    assert len(distinct) == 4


def test_different_seeds_give_different_runs() -> None:
    env = ShiftGrid(**CONFIG)
    layouts = []
    for seed in range(6):
        env.reset(seed=seed)
        layouts.append(env.layout)
    assert all(layouts[i] != layouts[j] for i in range(6) for j in range(i))
    starts = {tuple(map(tuple, layout.starts)) for layout in layouts}
    assert len(starts) == 6


def test_layouts_and_starts_do_not_depend_on_the_actions() -> None:
    def layouts_with(action_seed: int) -> list[Layout]:
        env = ShiftGrid(**CONFIG)
        rng = np.random.default_rng(action_seed)
        seen = []
        env.reset(seed=5)
        for _ in range(6):
            seen.append(env.layout)
            while env.agents:
                env.step({a: int(rng.integers(4)) for a in env.agents})
            env.reset()
        return seen

    assert layouts_with(0) == layouts_with(1)


def test_starts_stay_fixed_for_the_whole_run() -> None:
    env = ShiftGrid(**CONFIG)
    env.reset(seed=9)
    first = env.layout.starts.copy()
    for _ in range(9):
        env.reset()
        np.testing.assert_array_equal(env.layout.starts, first)


@pytest.mark.parametrize(
    "schedule_name", ["FullResample", "TargetOnly", "ObstaclesOnly", "DriftObstacles"]
)
def test_reset_to_an_episode_equals_reaching_it_by_successive_resets(schedule_name: str) -> None:
    import d2cbrl.env as env_module

    def schedule() -> Any:
        return getattr(env_module, schedule_name)()

    walker = ShiftGrid(**CONFIG, shift_schedule=schedule())
    rng = np.random.default_rng(0)
    walked = [walker.reset(seed=77)]
    for _ in range(9):
        while walker.agents:  # actions in between must not matter
            walker.step({a: int(rng.integers(4)) for a in walker.agents})
        walked.append(walker.reset())

    for episode in (9, 0, 4, 5, 1):  # random access, in any order, with a fresh schedule
        jumper = ShiftGrid(**CONFIG, shift_schedule=schedule())
        observations, infos = jumper.reset(seed=77, options={"episode": episode})
        assert_observations_equal(observations, walked[episode][0])
        assert infos == walked[episode][1]
        assert jumper.episode == episode
        assert jumper.layout_index == episode // CONFIG["shift_every"]
        if episode < 9:  # and the run continues from there
            observations, infos = jumper.reset()
            assert jumper.episode == episode + 1
            assert_observations_equal(observations, walked[episode + 1][0])
            assert infos == walked[episode + 1][1]


@pytest.mark.parametrize("shift_every", [1, 3, 4])
def test_layout_shifts_exactly_at_multiples_of_shift_every(shift_every: int) -> None:
    env = ShiftGrid(grid_size=10, n_agents=2, view_size=5, n_obstacles=12, shift_every=shift_every)
    env.reset(seed=2)
    layouts, indices = [env.layout], [env.layout_index]
    for _ in range(12):
        env.reset()
        layouts.append(env.layout)
        indices.append(env.layout_index)
    assert indices == [episode // shift_every for episode in range(13)]
    for episode in range(1, 13):
        if episode % shift_every == 0:
            assert layouts[episode] != layouts[episode - 1], f"no shift at episode {episode}"
        else:
            assert layouts[episode] == layouts[episode - 1], f"shift inside a layout at {episode}"


def test_info_layout_is_the_layout_index() -> None:
    env = ShiftGrid(grid_size=10, n_agents=2, view_size=5, n_obstacles=5, shift_every=2)
    env.reset(seed=0)
    for episode in range(1, 6):
        _, infos = env.reset()
        assert all(info["layout"] == episode // 2 for info in infos.values())
        _, _, _, _, infos = env.step(dict.fromkeys(env.agents, 0))
        assert all(info["layout"] == episode // 2 for info in infos.values())


def test_a_new_seed_restarts_the_run_at_episode_zero() -> None:
    env = ShiftGrid(**CONFIG)
    env.reset(seed=4)
    first = env.layout
    for _ in range(5):
        env.reset()
    assert env.episode == 5
    env.reset(seed=4)
    assert env.episode == 0 and env.layout_index == 0 and env.layout == first


def test_reset_without_seed_draws_a_repeatable_seed_from_entropy() -> None:
    env_a, env_b = ShiftGrid(**CONFIG), ShiftGrid(**CONFIG)
    assert env_a.run_seed is None and env_a.episode == -1
    obs_a, _ = env_a.reset()
    env_b.reset()
    assert env_a.run_seed is not None and env_a.run_seed != env_b.run_seed
    assert env_a.episode == 0
    replay = ShiftGrid(**CONFIG)
    obs_replay, _ = replay.reset(seed=env_a.run_seed)
    assert replay.layout == env_a.layout
    assert_observations_equal(obs_a, obs_replay)


def test_layout_streams_are_apart_from_a_trainers_spawned_children() -> None:
    seed = 2024
    spec = LayoutSpec(seed, 10, 2, 5)
    ours = {float(spec.rng(k).random()) for k in range(4)}
    children = np.random.SeedSequence(seed).spawn(4)
    theirs = {float(np.random.default_rng(child).random()) for child in children}
    assert not ours & theirs
    assert len(ours) == 4  # one stream per layout
    assert float(spec.rng(2).random()) == float(LayoutSpec(seed, 10, 2, 5).rng(2).random())
