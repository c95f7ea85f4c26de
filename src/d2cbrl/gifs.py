"""GIFs of episodes: a random policy on a fresh ShiftGrid, or a trained run's final policy."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from d2cbrl.env import ShiftGrid
from d2cbrl.env.render import random_policy, rollout_frames, write_gif
from d2cbrl.recording import Frames
from d2cbrl.runs import load_learner, run_streams
from d2cbrl.training import make_env, run_episode


def render_random(
    out: Path,
    *,
    episodes: int = 1,
    seed: int = 0,
    grid_size: int = 30,
    n_agents: int = 2,
    fps: int = 8,
) -> None:
    """A GIF of ``episodes`` random-policy episodes of a default ShiftGrid."""
    env = ShiftGrid(grid_size=grid_size, n_agents=n_agents, render_mode="rgb_array")
    rng = np.random.default_rng(seed)
    frames: list[np.ndarray] = []
    for episode in range(episodes):
        frames += rollout_frames(env, random_policy(env, rng), seed=seed, episode=episode)
    write_gif(frames, out, fps=fps)


def render_run(run_dir: Path | None, out: Path, *, episodes: int = 1, fps: int = 8) -> None:
    """A GIF of the trained policy on the run's last ``episodes`` episodes (its final layout),
    acting as it did at the end of training (Fig. 2 with the final ε1, ε2; no learning)."""
    if run_dir is None:
        raise ValueError("render_run needs a run folder")
    config, learner = load_learner(run_dir)
    env = make_env(config, render_mode="rgb_array")
    env_seed, _ = run_streams(config.seed)
    first = max(0, config.episodes - episodes)
    frames = Frames()
    for episode in range(first, config.episodes):
        run_episode(
            env,
            learner,
            episode,
            learn=False,
            explore=True,
            reset_seed=env_seed if episode == first else None,
            observers=[frames],
        )
    write_gif(frames.frames, out, fps=fps)
