"""The POGEMA adapter against the real pogema package (skipped where the extra is absent)."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pytest

pogema = pytest.importorskip("pogema")

from pettingzoo.test import parallel_api_test  # noqa: E402  # after the importorskip
from pogema import GridConfig  # noqa: E402
from pogema.integrations.pettingzoo import parallel_env  # noqa: E402

from d2cbrl.env import EnvSpec, env_spec, protocol_test  # noqa: E402
from d2cbrl.env.core import bfs_distances  # noqa: E402
from d2cbrl.env.pogema import ACTION_NAMES, MOVES, PogemaEnv  # noqa: E402
from d2cbrl.env.render import (  # noqa: E402
    OBSTACLE,
    TARGET_MARK,
    agent_colour,
)

WALL = """
. # .
. # .
. # .
"""


def make(**kwargs: Any) -> PogemaEnv:
    defaults: dict[str, Any] = {
        "n_agents": 3,
        "view_size": 5,
        "height": 8,
        "width": 11,
        "density": 0.2,
        "shift_every": 2,
        "max_steps": 30,
    }
    return PogemaEnv(**{**defaults, **kwargs})


@pytest.mark.parametrize("targets", ["per_agent", "shared"])
@pytest.mark.parametrize("global_coords", [False, True])
@pytest.mark.parametrize("fixed", [False, True], ids=["random_map", "ascii_map"])
def test_keeps_the_protocol(targets: str, global_coords: bool, fixed: bool) -> None:
    kwargs: dict[str, Any] = {"targets": targets, "global_coords": global_coords}
    if fixed:
        kwargs["map"] = "......\n.##...\n......\n...#..\n......"
    protocol_test(make(**kwargs), seed=4, episodes=5, steps=30)


def test_pettingzoo_parallel_api() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # PettingZoo's advice against Dict observations
        parallel_api_test(make(global_coords=True), num_cycles=100)


def test_spaces_come_from_pogema_and_the_map_per_axis() -> None:
    env = make(global_coords=True)
    assert env_spec(env) == EnvSpec(3, (3, 5, 5), 5, (7, 10))
    assert ACTION_NAMES == ("wait", "up", "down", "left", "right")
    assert MOVES.tolist() == [list(m) for m in GridConfig().MOVES]


def test_views_are_pogemas_own_observations_as_bytes() -> None:
    env = make(targets="per_agent")
    observations, _ = env.reset(seed=5)
    layout = env._layout
    assert layout is not None
    reference = parallel_env(layout.env.pogema.unwrapped.grid_config)
    expected, _ = reference.reset()
    rng = np.random.default_rng(0)
    for _ in range(15):
        for i, agent in enumerate(env.possible_agents):
            if agent in observations:
                view = observations[agent]["view"]
                assert view.dtype == np.uint8
                np.testing.assert_array_equal(view, expected[f"player_{i}"])
                assert view[1, 2, 2] == 1  # POGEMA shows the agent itself at the centre
        if not env.agents:
            break
        actions = {a: int(rng.integers(5)) for a in env.agents}
        observations, *_ = env.step(actions)
        expected, *_ = reference.step(
            {f"player_{env.possible_agents.index(a)}": v for a, v in actions.items()}
        )


def test_the_map_edge_is_a_ring_of_obstacles_in_the_view() -> None:
    env = PogemaEnv(n_agents=1, view_size=5, map="...\n...\n...", targets="shared", max_steps=5)
    observations, infos = env.reset(seed=0)
    row, col = infos["agent_0"]["position"]
    view = observations["agent_0"]["view"][0]  # obstacle channel, agent at (2, 2)
    for i in range(5):
        for j in range(5):
            r, c = row - 2 + i, col - 2 + j
            on_ring = (r in (-1, 3) and -1 <= c <= 3) or (c in (-1, 3) and -1 <= r <= 3)
            assert view[i, j] == on_ring, (i, j)


@pytest.mark.parametrize("action", range(5))
def test_actions_move_as_named_and_off_the_map_is_a_stay_without_collision(action: int) -> None:
    env = PogemaEnv(n_agents=1, view_size=3, map="...\n...\n...", targets="shared", max_steps=5)
    for seed in range(6):
        _, infos = env.reset(seed=seed)
        start = np.array(infos["agent_0"]["position"])
        _, rewards, terminations, _, infos = env.step({"agent_0": action})
        wanted = start + MOVES[action]
        inside = ((wanted >= 0) & (wanted < 3)).all()
        assert np.array_equal(infos["agent_0"]["position"], wanted if inside else start)
        assert infos["agent_0"]["collision"] is False
        assert rewards["agent_0"] == -1.0 + 50.0 * terminations["agent_0"]


def test_a_move_into_an_obstacle_is_a_collision_with_the_papers_penalty() -> None:
    env = PogemaEnv(n_agents=1, view_size=3, map=WALL, targets="shared", max_steps=5)
    for seed in range(6):
        _, infos = env.reset(seed=seed)
        row, col = infos["agent_0"]["position"]
        toward_wall = 4 if col == 0 else 3  # right from column 0, left from column 2
        _, rewards, _, _, infos = env.step({"agent_0": toward_wall})
        assert infos["agent_0"]["position"] == (row, col)  # POGEMA: a silent stay
        assert infos["agent_0"]["collision"] is True and infos["agent_0"]["conflict"] is False
        assert rewards["agent_0"] == -51.0


def test_a_move_blocked_by_another_agent_is_a_conflict_not_a_collision() -> None:
    env = PogemaEnv(n_agents=2, view_size=3, map="..\n..", max_steps=5)
    found = 0
    for seed in range(40):
        _, infos = env.reset(seed=seed)
        first, second = (np.array(infos[a]["position"]) for a in env.possible_agents)
        step = second - first
        if np.abs(step).sum() != 1 or np.array_equal(env.targets_xy[0], second):
            continue
        toward = int(np.flatnonzero((MOVES == step).all(axis=1))[0])
        _, rewards, _, _, infos = env.step({"agent_0": toward, "agent_1": 0})
        assert infos["agent_0"]["position"] == tuple(first)
        assert infos["agent_0"]["conflict"] is True and infos["agent_0"]["collision"] is False
        assert rewards["agent_0"] == -1.0
        found += 1
    assert found >= 3


def test_pogemas_own_reward_is_an_option() -> None:
    env = make(reward="pogema", n_agents=2)
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    seen: set[float] = set()
    for _ in range(3):
        env.reset()
        while env.agents:
            _, rewards, terminations, _, _ = env.step({a: int(rng.integers(5)) for a in env.agents})
            for agent, value in rewards.items():
                assert value == (1.0 if terminations[agent] else 0.0)
                seen.add(value)
    assert seen == {0.0, 1.0}


def test_layouts_shift_every_n_episodes_and_are_cached_within_one() -> None:
    env = make(shift_every=3)
    env.reset(seed=2)
    first = env._layout
    maps = [env.obstacles.copy()]
    for e in range(1, 7):
        env.reset()
        assert env.layout_index == e // 3
        if e % 3:
            assert env._layout is first or env.layout_index > 0
        maps.append(env.obstacles.copy())
    assert np.array_equal(maps[0], maps[2]) and not np.array_equal(maps[2], maps[3])
    assert not np.array_equal(maps[3], maps[6])
    again = make(shift_every=3)
    again.reset(seed=2, options={"episode": 4})
    assert np.array_equal(again.obstacles, maps[4])
    other_seed = make(shift_every=3)
    other_seed.reset(seed=3)
    assert not np.array_equal(other_seed.obstacles, maps[0])


def test_shared_target_and_shortest_paths() -> None:
    env = make(targets="shared", n_agents=4)
    _, infos = env.reset(seed=8)
    targets = env.targets_xy
    assert (targets == targets[0]).all()
    distances = bfs_distances(env.obstacles, tuple(targets[0]))
    for agent in env.possible_agents:
        row, col = infos[agent]["position"]
        assert infos[agent]["shortest_path"] == distances[row, col] > 0


def test_per_agent_targets_differ_and_each_is_reachable() -> None:
    env = make(targets="per_agent", n_agents=4)
    _, infos = env.reset(seed=8)
    assert len({tuple(t) for t in env.targets_xy}) == 4
    for i, agent in enumerate(env.possible_agents):
        row, col = infos[agent]["position"]
        distances = bfs_distances(env.obstacles, tuple(env.targets_xy[i]))
        assert infos[agent]["shortest_path"] == distances[row, col] > 0


def test_isr_csr_and_episode_length_follow_from_the_rows_as_pogema_counts_them() -> None:
    env = make(n_agents=3, max_steps=25, density=0.1)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    outcomes = []
    for _ in range(12):
        env.reset()
        length, success = np.zeros(3), np.zeros(3, dtype=bool)
        while env.agents:
            _, _, terminations, _, infos = env.step({a: int(rng.integers(5)) for a in env.agents})
            for agent in terminations:
                i = env.possible_agents.index(agent)
                length[i] += 1
                success[i] |= infos[agent]["reached_target"]
        metrics = env.episode_metrics
        assert metrics["ISR"] == pytest.approx(success.mean())
        assert metrics["CSR"] == float(success.all())
        assert metrics["ep_length"] == pytest.approx(length.mean())
        outcomes.append(success.mean())
    assert 0 < np.mean(outcomes) < 1  # both outcomes were seen


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"view_size": 4}, "view_size must be odd"),
        ({"map": "..\n.#", "n_agents": 2}, "env.pogema.map has 3 free cells"),
        ({"map": "..\n.x"}, "only '.' and '#'"),
        ({"map": "...\n.."}, "row 1 has 2 cells"),
        ({"targets": "mine"}, "pogema.targets"),
        ({"collision_system": "bounce"}, "pogema.collision_system"),
        ({"render_mode": "human"}, "render_mode"),
        ({"density": 1.0}, "pogema.density"),
    ],
)
def test_bad_arguments_name_the_field(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        make(**kwargs)


def test_a_map_too_dense_to_place_the_team_is_an_error_naming_the_density() -> None:
    env = make(density=0.95, n_agents=6, height=6, width=6)
    with pytest.raises(ValueError, match=r"env\.pogema\.density"):
        env.reset(seed=0)


def test_bad_actions_are_refused_before_anything_moves() -> None:
    env = make(n_agents=2, global_coords=True)
    first, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"\[0, 5\)"):
        env.step({"agent_0": 5, "agent_1": 0})
    with pytest.raises(ValueError, match="missing action"):
        env.step({"agent_0": 1})
    observations, *_ = env.step({"agent_0": 0, "agent_1": 0})  # both wait: nothing moved
    for agent in env.possible_agents:
        assert np.array_equal(observations[agent]["position"], first[agent]["position"])


def _centre(frame: np.ndarray, cell: tuple[int, int], px: int) -> list[int]:
    """The RGB of the centre pixel of ``cell`` in a frame of ``px`` pixels per cell."""
    row, col = cell
    middle = (px - 2) // 2  # the centre of a cell's px − 1 interior pixels
    return frame[row * px + 1 + middle, col * px + 1 + middle].tolist()


@pytest.mark.parametrize("targets", ["per_agent", "shared"])
def test_rgb_frames_draw_the_map_the_agents_and_their_targets(targets: str) -> None:
    env = make(targets=targets, render_mode="rgb_array")
    _, infos = env.reset(seed=3)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
    px = 32  # the renderer's default for an 8 × 11 map: min(32, 480 // 11)
    assert frame.shape == (8 * px + 1, 11 * px + 1, 3)  # not square: rows × columns
    for cell in zip(*np.nonzero(env.obstacles), strict=True):
        assert _centre(frame, cell, px) == list(OBSTACLE)
    starts = {tuple(info["position"]) for info in infos.values()}
    shown = 0
    for i, agent in enumerate(env.possible_agents):
        assert _centre(frame, tuple(infos[agent]["position"]), px) == list(agent_colour(i))
        target = tuple(int(v) for v in env.targets_xy[i])
        if target not in starts:  # an agent standing there would hide it
            expected = TARGET_MARK if targets == "shared" else agent_colour(i)
            assert _centre(frame, target, px) == list(expected), f"target of {agent}"
            shown += 1
    assert shown > 0


def test_rgb_frames_follow_the_episode_and_drop_agents_that_finished() -> None:
    env = make(map="......\n......\n......", n_agents=2, targets="shared")
    env.render_mode = "rgb_array"
    _, infos = env.reset(seed=2)
    target = tuple(int(v) for v in env.targets_xy[0])
    frames, finished = [env.render()], []
    while env.agents:
        actions = {}
        for agent in env.agents:  # straight to the target: rows first, then columns
            row, col = infos[agent]["position"]
            if row != target[0]:
                actions[agent] = ACTION_NAMES.index("down" if target[0] > row else "up")
            else:
                actions[agent] = ACTION_NAMES.index("right" if target[1] > col else "left")
        _, _, terminations, _, infos = env.step(actions)
        frames.append(env.render())
        finished += [agent for agent, done in terminations.items() if done]
        for agent in env.possible_agents:  # exactly the agents on the grid are drawn
            colour = agent_colour(env.possible_agents.index(agent))
            drawn = bool((frames[-1] == colour).all(axis=2).any())
            assert drawn == (agent in env.agents), (len(frames), agent)
    assert sorted(finished) == env.possible_agents  # both reached the shared target
    assert len({frame.shape for frame in frames}) == 1 and len(frames) >= 3
