"""Several runs of Algorithm 1 in one process, in lockstep, their DQN updates (line 26) made
as one computation.

:func:`train_many` keeps up to ``concurrent`` runs going, each a :class:`~d2cbrl.training.Run`
with its own environment, case memories, replay, ε and random streams, and its own run folder.
Every round, each run makes one environment step of its episode (lines 7–25, first ending its
episode and beginning the next when that one is done); then one batched Eq. 10 update
(:class:`~d2cbrl.rl.pool.DQNPool`) covers the agents of all runs that are ready to learn.
Runs whose networks differ in shape, Eq. 10 constants or device get a pool each; a learner
whose DQN is not a per-agent :class:`~d2cbrl.rl.BatchedDQN` updates alone. Every run's files
and weights are byte-identical to :func:`~d2cbrl.training.train` of its config alone.
"""

from __future__ import annotations

import contextlib
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from d2cbrl.config import TrainConfig
from d2cbrl.rl import BatchedDQN
from d2cbrl.rl.pool import DQNPool, pool_key
from d2cbrl.runs import RunFolder, TrainResult, check_run_options, prepare_process
from d2cbrl.training import Episode, Run, watchers

__all__ = ["train_many"]


@dataclass
class _Lane:
    """One run of :func:`train_many` in progress: its place in ``configs``, its run, the
    episode it is in, and what holds its folder's lock and its observers (``stack``)."""

    index: int
    run: Run
    stack: contextlib.ExitStack
    episode: Episode | None = None

    def step(self) -> bool:
        """The run up to its next update (line 26): its episode ended (lines 29–33) and the
        next begun (line 5) if that one is done, then one step (lines 7–25). False once the
        run has no episode left."""
        run = self.run
        while self.episode is None or self.episode.done:
            if self.episode is not None:
                run.record(self.episode.finish())
            if run.next_episode == run.config.episodes:
                return False
            self.episode = run.episode(run.next_episode)
        self.episode.step()
        return True


def _pools(lanes: list[_Lane]) -> list[tuple[DQNPool, list[_Lane]]]:
    """One :class:`~d2cbrl.rl.pool.DQNPool` per group of runs whose DQNs can share an update
    (learners whose DQN is not a per-agent :class:`~d2cbrl.rl.BatchedDQN` update alone)."""
    groups: dict[tuple[object, ...], list[tuple[BatchedDQN, _Lane]]] = {}
    for lane in lanes:
        dqn = lane.run.learner.dqn
        if lane.run.learner.poolable and isinstance(dqn, BatchedDQN):
            groups.setdefault(pool_key(dqn), []).append((dqn, lane))
    return [
        (DQNPool([dqn for dqn, _ in group]), [lane for _, lane in group])
        for group in groups.values()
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
    """Train several runs in lockstep, their DQN updates made as one computation (see the
    module docstring).

    Up to ``concurrent`` runs (default: all) step together; when a run finishes, the next
    config starts. Each run keeps its own folder, checkpoints and resume (the options are
    those of :func:`~d2cbrl.training.train`, applied to every run; ``out_dir`` and
    ``tensorboard`` are each one folder for all runs or one per config; each run has its own
    TensorBoard writer).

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
        check_run_options(folder, checkpoint_every, resume, threads)
    prepare_process(configs, threads, tensorboard=any(board is not None for board in boards))

    results: list[TrainResult | None] = [None] * len(configs)

    def failed(index: int, stack: contextlib.ExitStack, error: BaseException) -> None:
        """Release the run's folder and observers; report ``error`` or raise it."""
        stack.close()
        if on_error is None or not isinstance(error, Exception):
            raise error
        on_error(index, error)

    def finished(index: int, result: TrainResult) -> None:
        results[index] = result
        if on_finish is not None:
            on_finish(index, result)

    def advance(lane: _Lane) -> bool:
        """Step ``lane`` to its next update; False once it has finished (or failed)."""
        try:
            if lane.step():
                return True
            result = lane.run.finish()
        except BaseException as error:
            failed(lane.index, lane.stack, error)
            return False
        lane.stack.close()
        finished(lane.index, result)
        return False

    def start(index: int) -> _Lane | None:
        """Run ``index`` opened and stepped to its first update; None if it had finished
        before (or has now, or failed)."""
        stack = contextlib.ExitStack()
        try:
            folder = stack.enter_context(
                RunFolder(
                    out_dirs[index],
                    configs[index],
                    checkpoint_every=checkpoint_every,
                    resume=resume,
                )
            )
            stored = folder.result() if folder.finished else None
            if stored is None:
                observers = watchers(folder, progress, boards[index], position=index)
                lane = _Lane(
                    index, stack.enter_context(Run(configs[index], folder, observers)), stack
                )
        except BaseException as error:
            failed(index, stack, error)
            return None
        if stored is not None:  # it had finished before: nothing to train
            stack.close()
            finished(index, stored)
            return None
        return lane if advance(lane) else None

    waiting = deque(range(len(configs)))
    running: list[_Lane] = []
    try:
        pools: list[tuple[DQNPool, list[_Lane]]] = []
        changed = True
        while waiting or running:
            while waiting and len(running) < concurrent:
                lane = start(waiting.popleft())
                if lane is not None:
                    running.append(lane)
                    changed = True
            if changed:
                pools, changed = _pools(running), False
            for pool, group in pools:  # line 26 of every run, as one computation per pool
                pool.update([k for k, lane in enumerate(group) if lane.run.learner.update_due()])
            for lane in running:
                if not lane.run.learner.poolable:
                    lane.run.learner.update()
            still = [lane for lane in running if advance(lane)]
            changed = changed or len(still) != len(running)
            running = still
    finally:
        for lane in running:  # an error: the other runs stop (their checkpoints stay valid)
            lane.stack.close()
    return results
