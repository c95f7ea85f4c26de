"""Algorithm 1 of the paper: the one place where the environment meets the learners.

``train(config) -> TrainResult`` is a pure function of the config (one seed → bit-identical
episodes and weights), so a sweep maps it over many configs. With ``out_dir`` it keeps the run
folder (docs/design.md#run-folder) (:mod:`d2cbrl.runs`). A finished run is never redone: calling
``train``
again returns the stored result. With ``resume=True`` an interrupted run continues from its
last checkpoint, and its final ``episodes.csv`` and ``summary.json`` are byte-identical to an
uninterrupted run's.
"""

from __future__ import annotations

import contextlib
from collections import deque
from collections.abc import Callable, Collection, Generator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch

from d2cbrl import episodes, kernels, metrics
from d2cbrl.cbr import make_problem
from d2cbrl.config import TrainConfig
from d2cbrl.env import EpisodicGridEnv
from d2cbrl.env import make_env as make_world
from d2cbrl.io import atomic_write_json, run_folder_lock
from d2cbrl.learners import Branch, Choice, Learner, make_learner
from d2cbrl.monitor import TensorBoardMonitor, require_tensorboard
from d2cbrl.recording import RECORDINGS_DIR, Step, check_record_episodes, write_recording
from d2cbrl.rl import BatchedDQN, Transition
from d2cbrl.rl.device import resolve_device
from d2cbrl.rl.pool import DQNPool, pool_key
from d2cbrl.runs import (
    EpisodeRows,
    TrainResult,
    load_result,
    restore_run_state,
    run_streams,
    save_run_state,
    write_config,
)

__all__ = ["TrainResult", "make_env", "run_episode", "run_streams", "train", "train_many"]

T = TypeVar("T")


@dataclass
class _EpisodeStats:
    """Per-agent counters of one episode, (N,) arrays."""

    n_agents: int

    def __post_init__(self) -> None:
        n = self.n_agents
        self.ret = np.zeros(n, dtype=np.float64)
        self.length = np.zeros(n, dtype=np.int64)
        self.success = np.zeros(n, dtype=bool)
        self.collisions = np.zeros(n, dtype=np.int64)
        self.case_collisions = np.zeros(n, dtype=np.int64)  # collisions on a case's action
        self.branch_counts = np.zeros((n, len(Branch)), dtype=np.int64)


def make_env(config: TrainConfig, render_mode: str | None = None) -> EpisodicGridEnv:
    """The environment of ``config.env`` (:func:`d2cbrl.env.make_env`)."""
    return make_world(config.env, render_mode=render_mode)


# -- Algorithm 1 --------------------------------------------------------------------------


def _stack(
    observations: dict[str, dict[str, np.ndarray]],
    names: list[str],
    mask: np.ndarray,
    view_shape: tuple[int, int, int],
    global_coords: bool,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Observations of the agents in ``mask`` → views (N,C,F,F) uint8, positions (N,2) or None.

    Rows of agents outside ``mask`` stay zero (they are neither acted for nor stored)."""
    n = len(names)
    views = np.zeros((n, *view_shape), dtype=np.uint8)
    positions = np.zeros((n, 2), dtype=np.int64) if global_coords else None
    for i in np.flatnonzero(mask):
        obs = observations[names[i]]
        views[i] = obs["view"]
        if positions is not None:
            positions[i] = obs["position"]
    return views, positions


def _frame(env: EpisodicGridEnv) -> np.ndarray:
    frame = env.render()
    if not isinstance(frame, np.ndarray):
        raise ValueError("frames need an environment with render_mode='rgb_array'")
    return frame


def run_episode(
    env: EpisodicGridEnv,
    learner: Learner,
    episode: int,
    *,
    learn: bool = True,
    explore: bool | None = None,
    reset_seed: int | None = None,
    frames: list[np.ndarray] | None = None,
) -> EpisodeRows:
    """One episode of Algorithm 1 (lines 5–33); returns one row per agent.

    ``reset_seed`` starts the environment's run at ``episode`` (first episode or a resume);
    otherwise the environment advances to its next episode. ``learn=False`` leaves the learner's
    memories and weights untouched (evaluation); it also acts greedily (ε1 = ε2 = 0) unless
    ``explore=True`` keeps the learner's current ε1, ε2.
    ``frames`` (env in ``rgb_array`` mode) collects a picture after the reset and every step.
    """
    steps = _episode_steps(
        env, learner, episode, learn=learn, explore=explore, reset_seed=reset_seed, frames=frames
    )
    return _updating(steps)


def _updating(steps: Generator[Learner, None, T]) -> T:
    """Drive ``steps`` (a run or an episode), making each update it yields for (line 26) at
    once with the learner's own DQN; its return value."""
    try:
        learner = next(steps)
        while True:
            learner.update()
            learner = steps.send(None)
    except StopIteration as stop:
        return stop.value


def _episode_steps(
    env: EpisodicGridEnv,
    learner: Learner,
    episode: int,
    *,
    learn: bool,
    explore: bool | None,
    reset_seed: int | None,
    frames: list[np.ndarray] | None,
    trace: list[Step] | None = None,
) -> Generator[Learner, None, EpisodeRows]:
    """:func:`run_episode` as a generator that yields the learner where Algorithm 1 makes its
    update (line 26), so that whoever drives it decides how: alone (:func:`_updating`) or
    pooled with other runs (:func:`train_many`). Returns the episode's rows. ``trace`` collects
    a :class:`~d2cbrl.recording.Step` per agent and step."""
    config = learner.config.env
    explore = learn if explore is None else explore
    if reset_seed is not None:
        observations, infos = env.reset(seed=reset_seed, options={"episode": episode})
    else:
        observations, infos = env.reset()
    if env.episode != episode:
        raise RuntimeError(f"environment is at episode {env.episode}, expected {episode}")
    n = learner.n_agents
    names = list(env.possible_agents)
    shortest_path = [int(infos[a]["shortest_path"]) for a in names]
    cells = np.array([infos[a]["position"] for a in names], dtype=np.int64)  # (N, 2)
    epsilons = (learner.epsilon_case, learner.epsilon_dqn)
    stats = _EpisodeStats(n)
    learner.begin_episode(episode, cells)  # line 5: clear the temporary case bases
    if frames is not None:
        frames.append(_frame(env))
    active = np.ones(n, dtype=bool)  # (N,) agents still on the grid
    views, positions = _stack(
        observations, names, active, learner.spec.view_shape, config.global_coords
    )
    step = 0
    while env.agents:  # line 6: not all agents done and step ≤ max_steps
        learner.receive(step)  # Eq. 9: CommO_j(t) = CommA_i(t − 1)
        active = np.array([a in env.agents for a in names])  # (N,)
        problems = [
            make_problem(views[i], None if positions is None else positions[i])
            if active[i]
            else None
            for i in range(n)
        ]
        choices = learner.select_actions(problems, views, positions, explore=explore)  # 7–21
        actions = {names[i]: c.action for i, c in enumerate(choices) if c is not None}
        observations, rewards, terminations, _, infos = env.step(actions)  # line 22
        next_views, next_positions = _stack(
            observations, names, active, learner.spec.view_shape, config.global_coords
        )

        action = np.zeros(n, dtype=np.int64)
        reward = np.zeros(n, dtype=np.float32)
        terminated = np.zeros(n, dtype=bool)
        from_case = np.zeros(n, dtype=bool)
        cells_before = cells.copy()
        reached: list[int] = []
        for i, choice in enumerate(choices):  # lines 23–27, bookkeeping per agent
            if choice is None:
                continue
            agent, info = names[i], infos[names[i]]
            action[i] = choice.action
            reward[i] = rewards[agent]
            terminated[i] = terminations[agent]
            from_case[i] = choice.branch is Branch.CASE
            cells[i] = info["position"]
            stats.ret[i] += rewards[agent]
            stats.length[i] += 1
            stats.collisions[i] += bool(info["collision"])
            stats.case_collisions[i] += bool(info["collision"]) and bool(from_case[i])
            stats.branch_counts[i, choice.branch] += 1
            if info["reached_target"]:
                stats.success[i] = True
                reached.append(i)
            if trace is not None:
                trace.append(
                    _step_record(step, i, choice, cells_before[i], cells[i], info, reward[i])
                )
        if learn:
            learner.reuse(problems, choices, cells_before)  # line 24, Eq. 5
            learner.store(
                Transition(
                    view=views,
                    position=positions,
                    action=action,
                    reward=reward,
                    next_view=next_views,
                    next_position=next_positions,
                    terminated=terminated,
                    from_case=from_case,
                ),
                active,
            )  # line 25
            for i in reached:  # Eq. 8: CommA_i(t) = OwnTCB_i(t) when the objective is reached
                learner.communicate(step, i, cells)
            yield learner  # line 26, Eq. 10: the driver updates the learner's DQN here
        views, positions = next_views, next_positions
        step += 1
        if frames is not None:
            frames.append(_frame(env))

    success = [bool(s) for s in stats.success]
    if learn:
        learner.end_episode(success)  # lines 29–33: Revise, Retain, decay ε1 and ε2
    return _episode_rows(episode, stats, learner, epsilons, env.layout_index, shortest_path)


def _step_record(
    step: int,
    agent: int,
    choice: Choice,
    cell: np.ndarray,
    next_cell: np.ndarray,
    info: dict[str, Any],
    reward: float,
) -> Step:
    source = "random" if choice.branch.is_random else choice.branch.name.lower()
    return Step(
        step=step,
        agent=agent,
        cell=(int(cell[0]), int(cell[1])),
        next_cell=(int(next_cell[0]), int(next_cell[1])),
        action=int(choice.action),
        source=source,
        collision=bool(info["collision"]),
        reward=float(reward),
        reached_target=bool(info["reached_target"]),
    )


def _episode_rows(
    episode: int,
    stats: _EpisodeStats,
    learner: Learner,
    epsilons: tuple[float, float],
    layout: int,
    shortest_path: list[int],
) -> EpisodeRows:
    """The episode's rows of ``episodes.csv``, one per agent (episodes.EPISODE_COLUMNS)."""
    sent, received = learner.messages()
    uses_cases = learner.memory.uses_cases
    team_cases = learner.team_case_base_size()
    rows: EpisodeRows = []
    for i in range(learner.n_agents):
        counts = stats.branch_counts[i]
        rows.append(
            {
                "episode": episode,
                "agent": i,
                "return": float(stats.ret[i]),
                "length": int(stats.length[i]),
                "success": int(stats.success[i]),
                "collisions": int(stats.collisions[i]),
                "case_collisions": int(stats.case_collisions[i]),
                "n_random": int(counts[Branch.RANDOM_CASE] + counts[Branch.RANDOM_DQN]),
                "n_case": int(counts[Branch.CASE]),
                "n_dqn": int(counts[Branch.DQN]),
                "cases_reused": len(learner.reused[i]),
                "case_base_size": learner.case_base_size(i),
                "team_case_base_size": team_cases,
                "messages_sent": int(sent[i]),
                "messages_received": int(received[i]),
                "epsilon_case": float(epsilons[0]) if uses_cases else 0.0,  # IDQN has no ε1
                "epsilon_dqn": float(epsilons[1]),
                "layout": int(layout),
                "shortest_path": shortest_path[i],
            }
        )
    return rows


class _Progress:
    """A tqdm bar showing episode, recent success rate and case-base size (or nothing)."""

    def __init__(
        self, enabled: bool, start: int, total: int, label: str, position: int | None = None
    ) -> None:
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(
                total=total,
                initial=start,
                desc=label,
                unit="ep",
                dynamic_ncols=True,
                position=position,
            )
        self.recent: deque[float] = deque(maxlen=10)

    def update(self, rows: list[dict[str, int | float]]) -> None:
        self.recent.append(float(np.mean([r["success"] for r in rows])))
        if self.bar is not None:
            self.bar.set_postfix(
                success=f"{np.mean(self.recent):.2f}",
                cases=int(max(r["case_base_size"] for r in rows)),
                refresh=False,
            )
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _check_options(
    out_dir: Path | str | None, checkpoint_every: int | None, resume: bool, threads: int | None
) -> None:
    if checkpoint_every is not None and (
        isinstance(checkpoint_every, bool) or not isinstance(checkpoint_every, int)
    ):
        raise ValueError(f"checkpoint_every must be a positive integer, got {checkpoint_every!r}")
    if checkpoint_every is not None and checkpoint_every < 1:
        raise ValueError(f"checkpoint_every must be ≥ 1, got {checkpoint_every}")
    if checkpoint_every is not None and out_dir is None:
        raise ValueError("checkpoint_every needs out_dir (checkpoints live in the run folder)")
    if resume and out_dir is None:
        raise ValueError("resume needs out_dir (the run folder to resume)")
    if threads is not None and (
        isinstance(threads, bool) or not isinstance(threads, int) or threads < 1
    ):
        raise ValueError(f"threads must be a positive integer, got {threads!r}")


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
    """
    if not isinstance(config, TrainConfig):
        raise ValueError(f"config must be a TrainConfig, got {type(config).__name__}")
    _check_options(out_dir, checkpoint_every, resume, threads)
    record = check_record_episodes(record_episodes, config.episodes)
    if record and out_dir is None:
        raise ValueError("record_episodes needs out_dir (recordings live in the run folder)")
    if tensorboard is not None:
        require_tensorboard()
    kernels.check(config.native_kernels)  # other kernels than asked for: fail before writing
    if threads is not None:
        torch.set_num_threads(threads)
    resolve_device(config.device)  # a device this machine lacks fails before anything is written
    return _updating(
        _run_steps(config, out_dir, checkpoint_every, resume, progress, None, tensorboard, record)
    )


def _run_steps(
    config: TrainConfig,
    out_dir: Path | str | None,
    checkpoint_every: int | None,
    resume: bool,
    progress: bool,
    position: int | None,
    tensorboard: Path | str | None = None,
    record: frozenset[int] = frozenset(),
) -> Generator[Learner, None, TrainResult]:
    """One run of :func:`train` as a generator that yields its learner at every update (the
    driver makes it); returns the run's result. Holds the run folder's lock while it runs, and
    its TensorBoard writer (``<tensorboard>/<run_id>/``), if any, until it ends or fails."""
    run_id = config.run_id()
    run_dir = None if out_dir is None else Path(out_dir) / run_id
    # one writer per run folder (a second one waits)
    with run_folder_lock(run_dir), contextlib.ExitStack() as stack:
        if run_dir is not None and (run_dir / "summary.json").exists():
            return load_result(run_dir)

        env_seed, learner_seeds = run_streams(config.seed)
        env = make_env(config, render_mode="rgb_array" if record else None)
        learner = make_learner(config, learner_seeds)
        rows: EpisodeRows = []
        start = 0
        if run_dir is not None:
            checkpoint = run_dir / "checkpoint.pt"
            if resume and checkpoint.exists():
                start, rows = restore_run_state(checkpoint, config, learner)
            write_config(run_dir, config, start)
            episodes.write_episodes_csv(rows, run_dir / "episodes.csv")

        board = None
        if tensorboard is not None:  # closed when the run ends, fails or is closed
            board = stack.enter_context(TensorBoardMonitor(tensorboard, run_id, start=start))
        bar = _Progress(progress, start, config.episodes, f"{config.algo} {run_id}", position)
        for episode in range(start, config.episodes):
            recorded = episode in record
            frames: list[np.ndarray] | None = [] if recorded else None
            trace: list[Step] | None = [] if recorded else None
            episode_rows = yield from _episode_steps(
                env,
                learner,
                episode,
                learn=True,
                explore=None,
                reset_seed=env_seed if episode == start else None,
                frames=frames,
                trace=trace,
            )
            if frames is not None and trace is not None and run_dir is not None:
                write_recording(run_dir / RECORDINGS_DIR, episode, frames, trace)
            rows += episode_rows
            if run_dir is not None:
                episodes.append_episode_rows(episode_rows, run_dir / "episodes.csv")
                done = episode + 1
                if (
                    checkpoint_every is not None
                    and done % checkpoint_every == 0
                    and done < config.episodes
                ):
                    save_run_state(run_dir / "checkpoint.pt", config, learner, done, rows)
            if board is not None:
                board.episode(episode, episode_rows)
            bar.update(episode_rows)
        bar.close()

        summary = metrics.summarize(rows)
        if run_dir is not None:
            save_run_state(run_dir / "model.pt", config, learner, config.episodes, [])
            episodes.write_episodes_csv(rows, run_dir / "episodes.csv")
            atomic_write_json(run_dir / "summary.json", summary)  # last: marks the run finished
            (run_dir / "checkpoint.pt").unlink(missing_ok=True)
        return TrainResult(config, run_id, rows, summary, run_dir, start)


# -- many runs as one computation ---------------------------------------------------------


@dataclass
class _Running:
    """A run of :func:`train_many` in progress: where it is in ``configs``, its steps, and the
    learner that its last yield asked to update."""

    index: int
    steps: Generator[Learner, None, TrainResult]
    learner: Learner


def _pools(running: list[_Running]) -> list[tuple[DQNPool, list[_Running]]]:
    """One :class:`~d2cbrl.rl.pool.DQNPool` per group of runs whose DQNs can share an update
    (learners whose DQN is not a per-agent :class:`~d2cbrl.rl.BatchedDQN` update alone)."""
    groups: dict[tuple[object, ...], list[tuple[BatchedDQN, _Running]]] = {}
    for run in running:
        dqn = run.learner.dqn
        if run.learner.poolable and isinstance(dqn, BatchedDQN):
            groups.setdefault(pool_key(dqn), []).append((dqn, run))
    return [
        (DQNPool([dqn for dqn, _ in group]), [run for _, run in group]) for group in groups.values()
    ]


def _per_config(
    folder: Path | str | Sequence[Path | str | None] | None, count: int, name: str
) -> list[Path | str | None]:
    """``folder`` (one for all configs, or one per config) as one entry per config."""
    if folder is None or isinstance(folder, str | Path):
        return [folder] * count
    folders: list[Path | str | None] = list(folder)
    if len(folders) != count:
        raise ValueError(
            f"{name} has {len(folders)} folders for {count} configs; give one folder, or one "
            "per config"
        )
    return folders


def train_many(
    configs: Sequence[TrainConfig],
    *,
    out_dir: Path | str | Sequence[Path | str] | None = None,
    concurrent: int | None = None,
    checkpoint_every: int | None = None,
    resume: bool = False,
    progress: bool = False,
    threads: int | None = None,
    on_error: Callable[[int, Exception], None] | None = None,
    on_finish: Callable[[int, TrainResult], None] | None = None,
    tensorboard: Path | str | Sequence[Path | str | None] | None = None,
) -> list[TrainResult | None]:
    """Train several runs in lockstep, their DQN updates made as one computation.

    Up to ``concurrent`` runs (default: all) step together, each with its own environment,
    case memories, replay, ε and random streams; after every environment step of every run,
    one batched Eq. 10 update covers the agents of all runs that are ready to learn
    (:class:`~d2cbrl.rl.pool.DQNPool`; runs whose networks differ in shape, Eq. 10 constants
    or device get a pool each). When a run finishes, the next config starts. Every run's
    ``episodes.csv``, ``summary.json`` and weights are byte-identical to :func:`train` of that
    config alone; each run keeps its own folder, checkpoints and resume (the options are those
    of :func:`train`, applied to every run; ``out_dir`` and ``tensorboard`` are each one folder
    for all runs or one per config; each run has its own TensorBoard writer).

    A run that raises stops the others, unless ``on_error(index, error)`` is given: then the
    failed run is reported to it and dropped, its result is None, and the others go on.
    ``on_finish(index, result)`` is called as each run ends. Returns the results in the order
    of ``configs``.
    """
    configs = list(configs)
    for i, config in enumerate(configs):
        if not isinstance(config, TrainConfig):
            raise ValueError(f"configs[{i}] must be a TrainConfig, got {type(config).__name__}")
    if concurrent is None:
        concurrent = max(len(configs), 1)
    if isinstance(concurrent, bool) or not isinstance(concurrent, int) or concurrent < 1:
        raise ValueError(f"concurrent must be a positive integer, got {concurrent!r}")
    out_dirs = _per_config(out_dir, len(configs), "out_dir")
    boards = _per_config(tensorboard, len(configs), "tensorboard")
    folders = {
        (None if d is None else Path(d), c.run_id()) for d, c in zip(out_dirs, configs, strict=True)
    }
    if len(folders) != len(configs):
        raise ValueError("configs of train_many must differ (each run has its own folder)")
    for folder in out_dirs or [None]:
        _check_options(folder, checkpoint_every, resume, threads)
    if any(board is not None for board in boards):
        require_tensorboard()
    if len({config.native_kernels for config in configs}) > 1:
        raise ValueError("configs of train_many share one process: mixed native_kernels")
    for config in configs[:1]:
        kernels.check(config.native_kernels)
    if threads is not None:
        torch.set_num_threads(threads)
    for config in configs:
        resolve_device(config.device)

    results: list[TrainResult | None] = [None] * len(configs)
    waiting = deque(range(len(configs)))
    running: list[_Running] = []

    def advance(run: _Running, first: bool) -> bool:
        """Step ``run`` to its next update; False once it has finished (or failed)."""
        try:
            run.learner = next(run.steps) if first else run.steps.send(None)
        except StopIteration as stop:
            results[run.index] = stop.value
            if on_finish is not None:
                on_finish(run.index, stop.value)
            return False
        except Exception as error:
            if on_error is None:
                raise
            on_error(run.index, error)
            return False
        return True

    try:
        pools: list[tuple[DQNPool, list[_Running]]] = []
        changed = True
        while waiting or running:
            while waiting and len(running) < concurrent:
                index = waiting.popleft()
                steps = _run_steps(
                    configs[index],
                    out_dirs[index],
                    checkpoint_every,
                    resume,
                    progress,
                    index,
                    boards[index],
                )
                run = _Running(index, steps, learner=None)  # type: ignore[arg-type]  # set next
                if advance(run, first=True):
                    running.append(run)
                    changed = True
            if changed:
                pools, changed = _pools(running), False
            for pool, group in pools:  # line 26 of every run, as one computation per pool
                pool.update([k for k, run in enumerate(group) if run.learner.update_due()])
            for run in running:
                if not run.learner.poolable:
                    run.learner.update()
            still = [run for run in running if advance(run, first=False)]
            changed = changed or len(still) != len(running)
            running = still
    finally:
        for run in running:  # an error: the other runs stop (their checkpoints stay valid)
            run.steps.close()
    return results
