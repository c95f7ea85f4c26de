"""Recordings of chosen training episodes, as they happened: a GIF and a step-by-step trace.

``train(..., record_episodes={e, …})`` (``d2cbrl train --record-episodes E,…``) renders each
listed episode while the run trains it and writes, into ``<run_dir>/recordings/``:

- ``episode_<e>.gif`` — the grid after the reset and after every step;
- ``episode_<e>_steps.csv`` — one row per agent and step (:data:`STEP_COLUMNS`): the cell the
  agent moved from and to, its action, which leaf of Fig. 2 chose it (``source``: ``case``,
  ``dqn``, ``random``), whether it collided, its reward, whether it reached the target.

Rendering reads the environment and draws nothing from any random stream, so a recorded run's
``episodes.csv`` is byte-identical to the same run unrecorded (tested). This is how to look at
one episode of a run — a typical failure after a shift, say — without changing it.

Both are observers of the run (:mod:`d2cbrl.observers`): :class:`Recorder` writes the listed
episodes, :class:`Frames` collects the pictures of every episode it watches (for a GIF). They
need an environment that draws ``rgb_array`` frames (ShiftGrid and POGEMA's adapter do);
:func:`check_frames` refuses any other before a run folder is written.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Collection, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from d2cbrl.env import EpisodicGridEnv
from d2cbrl.env.factory import render_modes
from d2cbrl.env.render import write_gif
from d2cbrl.io import atomic_write_bytes
from d2cbrl.observers import Observer
from d2cbrl.runs import EpisodeRows
from d2cbrl.steps import StepOutcome

if TYPE_CHECKING:
    from d2cbrl.config import EnvConfig

__all__ = [
    "RECORDINGS_DIR",
    "STEP_COLUMNS",
    "Frames",
    "Recorder",
    "Step",
    "check_frames",
    "check_record_episodes",
    "step_records",
    "write_recording",
]

RECORDINGS_DIR = "recordings"
STEP_COLUMNS = (
    "episode",
    "step",
    "agent",
    "row",
    "col",
    "next_row",
    "next_col",
    "action",
    "source",
    "collision",
    "reward",
    "reached_target",
)


class Step(NamedTuple):
    """One agent's step of a recorded episode (the trace's row without the episode)."""

    step: int
    agent: int
    cell: tuple[int, int]  # before the move
    next_cell: tuple[int, int]  # after it
    action: int
    source: str  # "case", "dqn" or "random"
    collision: bool
    reward: float
    reached_target: bool


def step_records(outcome: StepOutcome) -> list[Step]:
    """The trace rows of one step, one per agent that acted, in agent order."""
    records = []
    for i, choice in enumerate(outcome.choices):
        if choice is None:
            continue
        cell, next_cell = outcome.cells[i], outcome.next_cells[i]
        records.append(
            Step(
                step=outcome.step,
                agent=i,
                cell=(int(cell[0]), int(cell[1])),
                next_cell=(int(next_cell[0]), int(next_cell[1])),
                action=int(choice.action),
                source="random" if choice.branch.is_random else choice.branch.name.lower(),
                collision=bool(outcome.collision[i]),
                reward=float(np.float32(outcome.reward[i])),  # the reward as the replay holds it
                reached_target=bool(outcome.reached[i]),
            )
        )
    return records


def check_record_episodes(episodes: Collection[int], n_episodes: int) -> frozenset[int]:
    """The episodes to record as a set; ValueError naming ``record_episodes`` for one that is
    not an episode index of the run (an int in [0, n_episodes))."""
    chosen = set()
    for episode in episodes:
        if isinstance(episode, bool) or not isinstance(episode, int | np.integer):
            raise ValueError(f"record_episodes must hold episode indices, got {episode!r}")
        if not 0 <= episode < n_episodes:
            raise ValueError(
                f"record_episodes: episode {episode} is not in the run (0 … {n_episodes - 1})"
            )
        chosen.add(int(episode))
    return frozenset(chosen)


def check_frames(config: EnvConfig, option: str) -> None:
    """ValueError naming ``option`` (``record_episodes``, ``--gif``, …) when the environment of
    ``config`` (a run's ``config.env``) cannot draw ``rgb_array`` frames — checked from its
    class, before anything is built or written."""
    modes = render_modes(config)
    if "rgb_array" not in modes:
        raise ValueError(
            f"{option} needs an environment that draws rgb_array frames; env.kind={config.kind!r} "
            f"renders only {list(modes)}"
        )


def write_recording(
    folder: Path,
    episode: int,
    frames: Sequence[np.ndarray],
    steps: Sequence[Step],
    fps: int = 8,
    action_names: Sequence[str] | None = None,
) -> tuple[Path, Path]:
    """Write ``episode_<e>.gif`` and ``episode_<e>_steps.csv`` into ``folder``; their paths.

    ``action_names``: the name of each action by its value (the environment's
    ``action_names``); without it the trace writes the action's number."""
    gif = folder / f"episode_{episode}.gif"
    trace = folder / f"episode_{episode}_steps.csv"
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(STEP_COLUMNS)
    for s in steps:
        writer.writerow(
            (
                episode,
                s.step,
                s.agent,
                *s.cell,
                *s.next_cell,
                s.action if action_names is None else action_names[s.action],
                s.source,
                int(s.collision),
                repr(float(s.reward)),
                int(s.reached_target),
            )
        )
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(trace, buffer.getvalue().encode("utf-8"))
    write_gif(frames, gif, fps=fps)
    return gif, trace


def _frame(env: EpisodicGridEnv) -> np.ndarray:
    frame = env.render()
    if not isinstance(frame, np.ndarray):
        raise ValueError("frames need an environment with render_mode='rgb_array'")
    return frame


class Frames(Observer):
    """Collects a picture of the grid after each reset and each step, into :attr:`frames`."""

    needs_frames = True

    def __init__(self) -> None:
        self.frames: list[np.ndarray] = []

    def episode_started(self, env: EpisodicGridEnv, episode: int) -> None:
        self.frames.append(_frame(env))

    def step_taken(self, env: EpisodicGridEnv, outcome: StepOutcome) -> None:
        self.frames.append(_frame(env))


class Recorder(Observer):
    """Records each of ``episodes`` as the run trains it: its GIF and step trace, written
    into ``folder`` (a run folder's ``recordings/``) when the episode ends."""

    needs_frames = True

    def __init__(self, folder: Path, episodes: Collection[int]) -> None:
        self.folder = folder
        self.episodes = frozenset(episodes)
        self._frames: Frames | None = None  # of the episode being recorded, if any
        self._trace: list[Step] = []
        self._action_names: Sequence[str] | None = None

    def episode_started(self, env: EpisodicGridEnv, episode: int) -> None:
        self._frames, self._trace = None, []
        if episode in self.episodes:
            self._action_names = getattr(env, "action_names", None)
            self._frames = Frames()
            self._frames.episode_started(env, episode)

    def step_taken(self, env: EpisodicGridEnv, outcome: StepOutcome) -> None:
        if self._frames is not None:
            self._frames.step_taken(env, outcome)
            self._trace += step_records(outcome)

    def episode_finished(self, episode: int, rows: EpisodeRows) -> None:
        if self._frames is not None:
            write_recording(
                self.folder,
                episode,
                self._frames.frames,
                self._trace,
                action_names=self._action_names,
            )
            self._frames, self._trace = None, []
