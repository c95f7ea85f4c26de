"""Rendering: RGB frames show the world, text frames read back, GIFs of whole episodes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from d2cbrl.env import Action, Layout, ShiftGrid, random_policy, rollout_frames, write_gif
from d2cbrl.env.render import (
    BACKGROUND,
    GRID_LINE,
    OBSTACLE,
    TARGET_MARK,
    agent_colour,
    render_ansi,
    render_map_rgb,
    render_rgb,
)

PICTURE = """
    0 . . # .
    . . . . .
    . # . . 1
    . . . . .
    . . T . .
"""
PX = 10


def centre(frame: np.ndarray, row: int, col: int) -> tuple[int, ...]:
    """Colour of the centre pixel of cell (row, col)."""
    return tuple(int(v) for v in frame[row * PX + PX // 2, col * PX + PX // 2])


def draw(**kwargs: Any) -> np.ndarray:
    layout = Layout.from_ascii(PICTURE)
    return render_rgb(layout, layout.starts, np.ones(layout.n_agents, bool), cell_px=PX, **kwargs)


def test_rgb_frame_shows_obstacles_target_agents_and_grid_lines() -> None:
    frame = draw()
    assert frame.dtype == np.uint8 and frame.shape == (5 * PX + 1, 5 * PX + 1, 3)
    assert centre(frame, 0, 3) == OBSTACLE and centre(frame, 2, 1) == OBSTACLE
    assert centre(frame, 4, 2) == TARGET_MARK
    assert centre(frame, 0, 0) == agent_colour(0)
    assert centre(frame, 2, 4) == agent_colour(1)
    assert centre(frame, 1, 1) == BACKGROUND
    assert (frame[::PX, :] == GRID_LINE).all() and (frame[:, ::PX] == GRID_LINE).all()


def test_field_of_view_tint_covers_exactly_the_view() -> None:
    frame = draw(view_size=3)
    assert centre(frame, 1, 1) != BACKGROUND  # inside agent_0's 3×3 view
    assert centre(frame, 3, 0) == BACKGROUND  # outside every view
    assert centre(frame, 0, 3) == OBSTACLE  # obstacles stay readable


def test_agents_have_distinct_colours() -> None:
    colours = [agent_colour(i) for i in range(32)]
    assert len(set(colours)) == 32
    assert not {OBSTACLE, BACKGROUND, TARGET_MARK} & set(colours)


def test_agents_sharing_a_cell_are_all_drawn() -> None:
    layout = Layout.from_ascii(PICTURE)
    positions = np.array([[1, 1], [1, 1]])
    frame = render_rgb(layout, positions, np.ones(2, bool), cell_px=PX)
    cell = frame[PX + 1 : 2 * PX, PX + 1 : 2 * PX].reshape(-1, 3)
    colours = {tuple(int(v) for v in pixel) for pixel in cell}
    assert agent_colour(0) in colours and agent_colour(1) in colours


def test_a_map_draws_the_same_frame_as_the_layout_and_per_agent_targets_in_agent_colours() -> None:
    layout = Layout.from_ascii(PICTURE)
    everyone = np.ones(layout.n_agents, bool)
    same = render_map_rgb(layout.obstacles, [layout.target], layout.starts, everyone, cell_px=PX)
    assert np.array_equal(same, draw())  # ShiftGrid's frames are this function's
    wide = np.zeros((2, 4), bool)  # not square: 2 rows, 4 columns
    targets = np.array([[0, 3], [1, 0], [1, 0]])  # agents 1 and 2 share a target cell
    positions = np.array([[0, 0], [0, 1], [0, 2]])
    colours = [agent_colour(i) for i in range(3)]
    frame = render_map_rgb(wide, targets, positions, np.ones(3, bool), target_colours=colours)
    px = 32  # the default for a longest side of 4
    assert frame.shape == (2 * px + 1, 4 * px + 1, 3)
    assert tuple(int(v) for v in frame[px // 2, 3 * px + px // 2]) == agent_colour(0)
    shared = {tuple(int(v) for v in pixel) for pixel in frame[px + 1 : 2 * px, 1:px].reshape(-1, 3)}
    assert agent_colour(1) in shared and agent_colour(2) in shared and TARGET_MARK not in shared
    with pytest.raises(ValueError, match="target_colours has 1 colours for 3 targets"):
        render_map_rgb(wide, targets, positions, np.ones(3, bool), target_colours=colours[:1])


def test_agents_that_reached_the_target_are_not_drawn(make_env: Any) -> None:
    env, _, _ = make_env(
        """
        0 T .
        . . .
        1 . .
        """,
        render_mode="rgb_array",
    )
    env.step({"agent_0": Action.RIGHT, "agent_1": Action.UP})
    frame = env.render()
    assert isinstance(frame, np.ndarray)
    colours = {tuple(int(v) for v in pixel) for pixel in frame.reshape(-1, 3)}
    assert agent_colour(0) not in colours and agent_colour(1) in colours


def test_ansi_frame_reads_back_as_the_layout() -> None:
    env = ShiftGrid(grid_size=9, n_agents=4, view_size=3, n_obstacles=12, render_mode="ansi")
    env.reset(seed=6)
    text = env.render()
    assert isinstance(text, str)
    header, grid = text.split("\n", 1)
    assert header == "episode 0  layout 0  step 0/500"
    assert Layout.from_ascii(grid) == env.layout  # agents stand on their starts


def test_ansi_marks_shared_cells() -> None:
    layout = Layout.from_ascii(PICTURE)
    text = render_ansi(layout, np.array([[1, 1], [1, 1]]), np.ones(2, bool))
    assert text.splitlines()[1] == ". * . . ."


def test_write_gif_writes_every_frame_atomically(tmp_path: Path) -> None:
    frames = [np.full((12, 16, 3), shade, dtype=np.uint8) for shade in (0, 80, 160, 240, 80)]
    path = tmp_path / "episode.gif"
    write_gif(frames, path, fps=5)
    with Image.open(path) as gif:
        assert gif.n_frames == len(frames) and gif.size == (16, 12)
        assert gif.info["duration"] == 200
        gif.seek(3)
        assert np.asarray(gif.convert("RGB"))[0, 0].tolist() == [240, 240, 240]
    assert [p.name for p in tmp_path.iterdir()] == ["episode.gif"]  # no temp file left


def test_write_gif_keeps_the_total_duration_when_pillow_merges_repeats(tmp_path: Path) -> None:
    frames = [np.zeros((4, 4, 3), np.uint8)] * 3 + [np.full((4, 4, 3), 255, np.uint8)]
    write_gif(frames, tmp_path / "repeat.gif", fps=10)
    with Image.open(tmp_path / "repeat.gif") as gif:
        durations = []
        for index in range(gif.n_frames):
            gif.seek(index)
            durations.append(gif.info["duration"])
    assert sum(durations) == 400


@pytest.mark.parametrize(
    ("frames", "fps", "message"),
    [
        ([], 8, "at least one frame"),
        ([np.zeros((4, 4, 3), np.float32)], 8, "uint8"),
        ([np.zeros((4, 4), np.uint8)], 8, "shape"),
        ([np.zeros((4, 4, 3), np.uint8), np.zeros((4, 5, 3), np.uint8)], 8, "frame 1"),
        ([np.zeros((4, 4, 3), np.uint8)], 0, "fps"),
    ],
)
def test_write_gif_rejects_bad_input_and_leaves_old_files_alone(
    tmp_path: Path, frames: list[np.ndarray], fps: int, message: str
) -> None:
    path = tmp_path / "old.gif"
    path.write_bytes(b"old")
    with pytest.raises(ValueError, match=message):
        write_gif(frames, path, fps=fps)
    assert path.read_bytes() == b"old"


def test_rollout_frames_records_one_frame_per_step_plus_the_start() -> None:
    env = ShiftGrid(
        grid_size=8,
        n_agents=2,
        view_size=5,
        n_obstacles=6,
        max_steps=30,
        shift_every=2,
        render_mode="rgb_array",
    )
    frames = rollout_frames(env, random_policy(env, np.random.default_rng(0)), seed=3, episode=4)
    assert len(frames) == env.step_count + 1
    assert env.episode == 4 and env.layout_index == 2 and env.agents == []
    np.testing.assert_array_equal(frames[-1], env.render())
    again = rollout_frames(env, random_policy(env, np.random.default_rng(0)), seed=3, episode=4)
    assert all(np.array_equal(a, b) for a, b in zip(frames, again, strict=True))
    env.reset(seed=3, options={"episode": 4})
    np.testing.assert_array_equal(frames[0], env.render())


def test_rollout_frames_needs_rgb_array() -> None:
    env = ShiftGrid(grid_size=8, view_size=5, n_obstacles=6, render_mode="ansi")
    with pytest.raises(ValueError, match="rgb_array"):
        rollout_frames(env, random_policy(env, np.random.default_rng(0)), seed=0)


def test_random_policy_is_reproducible_and_valid() -> None:
    env = ShiftGrid(grid_size=8, n_agents=3, view_size=5, n_obstacles=6)
    observations, _ = env.reset(seed=0)
    picks = [random_policy(env, np.random.default_rng(5))(observations) for _ in range(2)]
    assert picks[0] == picks[1]
    assert set(picks[0]) == set(observations)
    many = random_policy(env, np.random.default_rng(1))
    seen = {a for _ in range(50) for a in many(observations).values()}
    assert seen == {0, 1, 2, 3}
