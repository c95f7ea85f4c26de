"""Algorithm 1 of the paper: the one place where the environment meets the learners.

An episode (lines 5–33) is an :class:`Episode`, a step at a time; a run (lines 1–34) is
:func:`train`, whose loop reads as the pseudocode. ``train(config) -> TrainResult`` is a pure
function of the config (one seed → bit-identical episodes and weights), so a sweep maps it
over many configs. With ``out_dir`` it keeps the run folder (:class:`~d2cbrl.runs.RunFolder`):
a finished run is never redone (``train`` returns the stored result), and with ``resume=True``
an interrupted run continues from its last checkpoint, its final ``episodes.csv`` and
``summary.json`` byte-identical to an uninterrupted run's. Progress bars, TensorBoard and
recordings watch a run as observers (:mod:`d2cbrl.observers`). Several runs train at once,
their updates pooled, with :func:`d2cbrl.lockstep.train_many`.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from d2cbrl import episodes, metrics
from d2cbrl.cbr import make_problem
from d2cbrl.config import TrainConfig
from d2cbrl.env import EpisodicGridEnv
from d2cbrl.env import make_env as make_world
from d2cbrl.learners import Learner, make_learner
from d2cbrl.monitor import TensorBoard
from d2cbrl.observers import Observer, ProgressBar
from d2cbrl.recording import RECORDINGS_DIR, Recorder, check_record_episodes
from d2cbrl.rl import Transition
from d2cbrl.runs import (
    EpisodeRows,
    RunFolder,
    TrainResult,
    check_run_options,
    prepare_process,
    run_schema,
    run_streams,
)
from d2cbrl.steps import EpisodeTally, stack_observations, step_outcome

__all__ = ["Episode", "Run", "TrainResult", "make_env", "run_episode", "run_streams", "train"]


def make_env(config: TrainConfig, render_mode: str | None = None) -> EpisodicGridEnv:
    """The environment of ``config.env`` (:func:`d2cbrl.env.make_env`)."""
    return make_world(config.env, render_mode=render_mode)


class Episode:
    """One episode of Algorithm 1 (lines 5–33), one environment step at a time.

    Making it is line 5; while not :attr:`done` (line 6), :meth:`step` makes lines 7–25 and
    the caller the update of line 26; :meth:`finish` makes lines 29–33 and returns one row
    per agent. ``reset_seed`` starts the environment's run at episode ``index`` (first
    episode or a resume); otherwise the environment advances to its next episode.
    ``learn=False`` leaves the learner's memories and weights untouched (evaluation; the
    caller makes no update); it also acts greedily (ε1 = ε2 = 0) unless ``explore=True``
    keeps the learner's current ε1, ε2. ``observers`` watch it (:mod:`d2cbrl.observers`).
    """

    def __init__(
        self,
        env: EpisodicGridEnv,
        learner: Learner,
        index: int,
        *,
        learn: bool = True,
        explore: bool | None = None,
        reset_seed: int | None = None,
        observers: Sequence[Observer] = (),
    ) -> None:
        self.env, self.learner, self.index, self.learn = env, learner, index, learn
        self.explore = learn if explore is None else explore
        self.observers = observers
        if reset_seed is not None:  # line 5: reset the environment ...
            obs, infos = env.reset(seed=reset_seed, options={"episode": index})
        else:
            obs, infos = env.reset()
        if env.episode != index:
            raise RuntimeError(f"environment is at episode {env.episode}, expected {index}")
        self.names = list(env.possible_agents)
        self.tally = EpisodeTally(learner, [int(infos[a]["shortest_path"]) for a in self.names])
        self.cells = np.array([infos[a]["position"] for a in self.names], dtype=np.int64)  # (N,2)
        learner.begin_episode(index, self.cells)  # ... and clear the temporary case bases
        for observer in observers:
            observer.episode_started(env, index)
        everyone = np.ones(learner.n_agents, dtype=bool)
        self.views, self.positions = stack_observations(obs, self.names, everyone, learner)
        self.t = 0  # the environment step

    @property
    def done(self) -> bool:
        """Line 6: all agents are done, or the step limit is reached."""
        return not self.env.agents

    def step(self) -> None:
        """Lines 7–25 of one environment step: every agent still on the grid acts (Fig. 2),
        the environment steps, and, when learning, the learner reuses and stores what
        happened and the agents that reached their target broadcast (Eq. 8)."""
        env, learner = self.env, self.learner
        learner.receive(self.t)  # Eq. 9: CommO_j(t) = CommA_i(t − 1)
        active = np.array([a in env.agents for a in self.names])  # (N,)
        positions = [None] * len(active) if self.positions is None else self.positions
        problems = [
            make_problem(v, p) if a else None
            for v, p, a in zip(self.views, positions, active, strict=True)
        ]
        choices = learner.select_actions(  # lines 7–21 (Fig. 2)
            problems, self.views, self.positions, explore=self.explore
        )
        actions = {self.names[i]: c.action for i, c in enumerate(choices) if c is not None}
        obs, rewards, terminated, _, infos = env.step(actions)  # line 22
        next_views, next_positions = stack_observations(obs, self.names, active, learner)
        outcome = step_outcome(self.t, self.names, choices, self.cells, rewards, terminated, infos)
        self.cells[:] = outcome.next_cells
        self.tally.add(outcome)
        learner.collided(choices, outcome.collision)  # beyond the paper: cbr.on_collision
        if self.learn:
            learner.reuse(problems, choices, outcome.cells)  # line 24, Eq. 5
            learner.store(
                Transition(
                    view=self.views,
                    position=self.positions,
                    action=outcome.action,
                    reward=outcome.reward.astype(np.float32),
                    next_view=next_views,
                    next_position=next_positions,
                    terminated=outcome.terminated,
                    from_case=outcome.from_case,
                ),
                active,
            )  # line 25
            for i in np.flatnonzero(outcome.reached):  # Eq. 8: CommA_i(t) = OwnTCB_i(t)
                learner.communicate(self.t, int(i), self.cells)
        for observer in self.observers:
            observer.step_taken(env, outcome)
        self.views, self.positions = next_views, next_positions
        self.t += 1

    def finish(self) -> EpisodeRows:
        """Lines 29–33, when learning: Revise, Retain, decay ε1 and ε2. The episode's rows
        of ``episodes.csv``, one per agent."""
        if self.learn:
            self.learner.end_episode([bool(s) for s in self.tally.success])
        rows = self.tally.rows(self.index, self.env.layout_index)
        for observer in self.observers:
            observer.episode_finished(self.index, rows)
        return rows


def run_episode(
    env: EpisodicGridEnv,
    learner: Learner,
    episode: int,
    *,
    learn: bool = True,
    explore: bool | None = None,
    reset_seed: int | None = None,
    observers: Sequence[Observer] = (),
) -> EpisodeRows:
    """One :class:`Episode` of Algorithm 1 (lines 5–33) on its own, updating the learner at
    line 26 when learning; one row per agent."""
    this = Episode(
        env,
        learner,
        episode,
        learn=learn,
        explore=explore,
        reset_seed=reset_seed,
        observers=observers,
    )
    while not this.done:
        this.step()
        if learn:
            learner.update()  # line 26, Eq. 10
    return this.finish()


class Run:
    """One run of Algorithm 1 in its folder: the environment, the learner (lines 1–3), the
    episode it starts at (0, or where a resume continues), its rows so far and the observers
    watching it. Use as a context manager; leaving it closes the observers."""

    def __init__(
        self, config: TrainConfig, folder: RunFolder, observers: Sequence[Observer] = ()
    ) -> None:
        self.config, self.folder, self.observers = config, folder, tuple(observers)
        self.env_seed, learner_seeds = run_streams(config.seed)
        frames = any(observer.needs_frames for observer in self.observers)
        self.env = make_env(config, render_mode="rgb_array" if frames else None)
        self.learner = make_learner(config, learner_seeds)  # lines 1–3: Q_i, Q'_i, CB_i
        self.start, self.rows = folder.start(self.learner)
        self.next_episode = self.start
        for observer in self.observers:
            observer.run_started(config, self.start)

    def episode(self, index: int) -> Episode:
        """Line 5 of episode ``index`` (the environment's run starts at the run's first)."""
        seed = self.env_seed if index == self.start else None
        return Episode(self.env, self.learner, index, reset_seed=seed, observers=self.observers)

    def record(self, rows: EpisodeRows) -> None:
        """Keep the rows of the episode that just ended, in the run folder too — in the columns
        the run began with (a run resumed from an older checkpoint keeps its schema)."""
        rows = episodes.project_rows(rows, run_schema(self.rows))
        self.rows += rows
        self.folder.record(self.next_episode, rows, self.learner, self.rows)
        self.next_episode += 1

    def finish(self) -> TrainResult:
        """The run's result once its last episode is recorded; completes the run folder."""
        summary = metrics.summarize(self.rows)
        self.folder.finish(self.learner, self.rows, summary)
        run_id = self.config.run_id()
        return TrainResult(self.config, run_id, self.rows, summary, self.folder.path, self.start)

    def __enter__(self) -> Run:
        return self

    def __exit__(self, *exc_info: object) -> None:
        for observer in self.observers:
            observer.close()


def train(
    config: TrainConfig,
    *,
    out_dir: Path | str | None = None,
    checkpoint_every: int | None = None,
    resume: bool = False,
    progress: bool = False,
    threads: int | None = None,
    tensorboard: Path | str | None = None,
    record_episodes: Collection[int] = (),
    observers: Sequence[Observer] = (),
) -> TrainResult:
    """Run Algorithm 1 for ``config.episodes`` episodes; see the module docstring.

    ``threads`` sets ``torch.set_num_threads`` (1 is fastest per process on these CPUs; results
    are bit-identical only for equal thread counts). ``tensorboard``: also write each episode's
    per-agent and team scalars to ``<tensorboard>/<run_id>/`` (:mod:`d2cbrl.monitor`; needs the
    ``tensorboard`` extra, else ImportError before anything is trained). A run that had
    finished before writes nothing there.

    ``record_episodes``: render each of these episodes as it is trained and write its GIF and
    step trace to ``<run_dir>/recordings/`` (:mod:`d2cbrl.recording`; needs ``out_dir``; the
    results are those of the same run unrecorded). Episodes a resume skips, or a finished run,
    are not recorded.

    ``observers``: your own :class:`~d2cbrl.observers.Observer` objects, shown the run as it
    trains (after the recordings, TensorBoard and progress bar asked for above); they only
    read, so the run's files are those of the same run unobserved.
    """
    if not isinstance(config, TrainConfig):
        raise ValueError(f"config must be a TrainConfig, got {type(config).__name__}")
    check_run_options(out_dir, checkpoint_every, resume, threads)
    record = check_record_episodes(record_episodes, config.episodes)
    if record and out_dir is None:
        raise ValueError("record_episodes needs out_dir (recordings live in the run folder)")
    prepare_process([config], threads, tensorboard=tensorboard is not None)
    with RunFolder(out_dir, config, checkpoint_every=checkpoint_every, resume=resume) as folder:
        if folder.finished:
            return folder.result()
        chosen = [*watchers(folder, progress, tensorboard, record), *observers]
        with Run(config, folder, chosen) as run:
            for e in range(run.start, config.episodes):  # line 4
                episode = run.episode(e)  # line 5
                while not episode.done:  # line 6
                    episode.step()  # lines 7–25
                    run.learner.update()  # line 26, Eq. 10
                run.record(episode.finish())  # lines 29–33
            return run.finish()


def watchers(
    folder: RunFolder,
    progress: bool,
    tensorboard: Path | str | None,
    record: Collection[int] = (),
    position: int | None = None,
) -> list[Observer]:
    """The observers of a run, as asked: its recordings, its TensorBoard writer, its progress
    bar (on line ``position``)."""
    chosen: list[Observer] = []
    if record and folder.path is not None:
        chosen.append(Recorder(folder.path / RECORDINGS_DIR, record))
    if tensorboard is not None:
        chosen.append(TensorBoard(tensorboard))
    if progress:
        chosen.append(ProgressBar(position))
    return chosen


def __getattr__(name: str) -> Any:
    if name == "train_many":  # its home is d2cbrl.lockstep, which builds on this module
        from d2cbrl.lockstep import train_many

        return train_many
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
