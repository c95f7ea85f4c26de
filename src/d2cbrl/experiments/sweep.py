"""Run the runs of an experiment grid, resumably, on any :class:`~.executors.Executor`.

:func:`run_sweep` writes each run to its folder (docs/design.md#run-folder)::

    <out_dir>/<experiment>/sweep.json           the grid: experiment, profile, runs (written first)
    <out_dir>/<experiment>/<run_id>/...         config.json, episodes.csv, summary.json, …
    <out_dir>/<experiment>/<run_id>/error.txt   only while the run's last attempt failed
    <out_dir>/<experiment>/<run_id>/.lock       only while a process writes the run
    <out_dir>/<experiment>/timings.csv          a row per run finished here: its wall/CPU time

With ``tensorboard=DIR`` each run also writes its scalars to ``DIR/<experiment>/<run_id>/``
(:mod:`d2cbrl.monitor`), one TensorBoard run per run of the sweep.

A run whose ``summary.json`` exists is finished and skipped without starting a worker; any
other run is (re)started with ``train(..., resume=True)``, so it continues from its last
checkpoint. Killing a sweep at any moment (Ctrl-C, SIGKILL) and rerunning the same call
therefore continues where it stopped, with results byte-identical to an uninterrupted sweep.
A run that raises does not stop the others: its error goes to ``error.txt`` and into the
:class:`SweepResult`. One process writes a run folder at a time (:func:`d2cbrl.io.run_folder_lock`):
a run whose folder another process is writing fails with "in use by another process" after a
wait, and its folder is left alone.

The same run (one run id: one config, so byte-identical results) often belongs to several
experiments of a sweep (a study's reference run). It is trained once, in the folder of the
first experiment that lists it, and its files (``config.json``, the episode table,
``model.pt``, ``summary.json``) are copied into the others' folders when it finishes — or at
the start of a later sweep, where it finished in one of them before.
"""

from __future__ import annotations

import contextlib
import datetime
import sys
import time
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

from d2cbrl import lockstep, timings, training
from d2cbrl.catalog import ALL_EXPERIMENTS, RunSpec
from d2cbrl.config import TrainConfig
from d2cbrl.env import require_packages
from d2cbrl.episodes import episodes_file
from d2cbrl.experiments.executors import Executor, SerialExecutor
from d2cbrl.experiments.outcomes import RunGroup, RunOutcome, SweepResult
from d2cbrl.experiments.progress import PLAIN_INTERVAL_S, SweepProgress
from d2cbrl.io import (
    RunFolderInUse,
    atomic_write_bytes,
    atomic_write_json,
    read_json,
    run_folder_lock,
)
from d2cbrl.monitor import require_tensorboard
from d2cbrl.provenance import source_commit

__all__ = ["ERROR_FILE", "SWEEP_FILE", "RunGroup", "RunOutcome", "SweepResult", "run_sweep"]

SWEEP_FILE = "sweep.json"
ERROR_FILE = "error.txt"
# A run folder's files (d2cbrl.runs) that a copy of a finished run takes, besides its episodes.
RUN_CONFIG, RUN_MODEL, RUN_SUMMARY = "config.json", "model.pt", "summary.json"
CHECKPOINT_FILE = "checkpoint.pt"
SWEEP_FORMAT = 1

# -- one run, in a worker ------------------------------------------------------------------


class _Task(NamedTuple):
    """What a worker needs for one run (picklable); ``position`` is its place in the sweep,
    ``tensorboard`` the folder of its experiment's TensorBoard runs (or None)."""

    position: int
    config: TrainConfig
    experiment_dir: Path
    checkpoint_every: int | None
    tensorboard: Path | None = None


class _TaskResult(NamedTuple):
    summary: dict[str, Any] | None
    error: str | None
    seconds: float
    cpu_seconds: float | None = None  # the worker's CPU time for this run (one run per process)
    trained_from: int | None = None  # the episode training began at (a checkpoint's on resume)
    machine: str | None = None  # the worker's CPU model (on Ray, not the driver's)
    git_commit: str | None = None  # the commit of the code the worker imported


def _describe(error: BaseException) -> str:
    return f"{type(error).__name__}: {error}"


def _record_error(run_dir: Path, error: BaseException) -> None:
    """Write ``error.txt`` (type, message, traceback) atomically."""
    text = _describe(error) + "\n\n" + "".join(traceback.format_exception(error))
    atomic_write_bytes(run_dir / ERROR_FILE, text.encode())


def _execute(task: _Task) -> _TaskResult:
    """Train (or resume) one run in its experiment folder; never raises an ``Exception``.

    Holds the run folder's lock throughout (``train`` takes it too), so that ``error.txt`` is
    written by the one writer of the folder; a folder in use by another process is reported,
    not touched. One torch thread, as every worker; the caller's thread count is restored
    afterwards (the serial executor runs this in the caller's process).
    """
    import torch

    threads = torch.get_num_threads()
    run_dir = task.experiment_dir / task.config.run_id()
    start, cpu_start = time.perf_counter(), time.process_time()
    try:
        with run_folder_lock(run_dir):
            try:
                result = training.train(
                    task.config,
                    out_dir=task.experiment_dir,
                    checkpoint_every=task.checkpoint_every,
                    resume=True,
                    progress=False,
                    threads=1,
                    tensorboard=task.tensorboard,
                )
            except Exception as error:
                _record_error(run_dir, error)
                return _TaskResult(None, _describe(error), time.perf_counter() - start)
            (run_dir / ERROR_FILE).unlink(missing_ok=True)  # a later attempt succeeded
    except RunFolderInUse as error:
        return _TaskResult(None, _describe(error), time.perf_counter() - start)
    finally:
        torch.set_num_threads(threads)
    return _TaskResult(
        result.summary,
        None,
        time.perf_counter() - start,
        time.process_time() - cpu_start,
        result.trained_from,
        timings.machine_name(),
        source_commit(),
    )


class _Lane(NamedTuple):
    """Runs that one worker trains with :func:`~d2cbrl.lockstep.train_many`, ``concurrent``
    at a time (``--runs-per-process``), their updates pooled."""

    tasks: tuple[_Task, ...]
    concurrent: int


def _execute_lane(lane: _Lane) -> list[_TaskResult]:
    """:func:`_execute` for the runs of a lane, in one process, in lockstep; one result per
    task, in order. A run that fails (or whose folder is in use) is recorded and the others
    go on; each run's seconds are from the lane's start to the run's end."""
    import torch

    threads = torch.get_num_threads()
    start = time.perf_counter()
    results: list[_TaskResult | None] = [None] * len(lane.tasks)
    ends: dict[int, float] = {}
    with contextlib.ExitStack() as locks:
        admitted: list[int] = []
        for k, task in enumerate(lane.tasks):
            try:
                locks.enter_context(run_folder_lock(task.experiment_dir / task.config.run_id()))
            except RunFolderInUse as error:
                results[k] = _TaskResult(None, _describe(error), time.perf_counter() - start)
            else:
                admitted.append(k)

        def failed(index: int, error: Exception) -> None:
            task = lane.tasks[admitted[index]]
            _record_error(task.experiment_dir / task.config.run_id(), error)
            results[admitted[index]] = _TaskResult(
                None, _describe(error), time.perf_counter() - start
            )

        try:
            trained = lockstep.train_many(
                [lane.tasks[k].config for k in admitted],
                out_dir=[lane.tasks[k].experiment_dir for k in admitted],
                concurrent=lane.concurrent,
                checkpoint_every=lane.tasks[0].checkpoint_every if lane.tasks else None,
                resume=True,
                threads=1,
                tensorboard=[lane.tasks[k].tensorboard for k in admitted],
                on_error=failed,
                on_finish=lambda index, _: ends.__setitem__(index, time.perf_counter() - start),
            )
        finally:
            torch.set_num_threads(threads)
        for index, (k, result) in enumerate(zip(admitted, trained, strict=True)):
            if result is None:
                continue
            task = lane.tasks[k]
            (task.experiment_dir / result.run_id / ERROR_FILE).unlink(missing_ok=True)
            results[k] = _TaskResult(result.summary, None, ends.get(index, 0.0))
    return [r if r is not None else _TaskResult(None, "not run", 0.0) for r in results]


def _lanes(tasks: Sequence[_Task], per_process: int, workers: int | None) -> list[_Lane]:
    """Deal ``tasks`` (in start order) round-robin into one lane per worker, or one lane per
    ``per_process`` tasks when the executor has no fixed number of workers."""
    count = -(-len(tasks) // per_process)  # ceil
    if workers is not None:
        count = min(count, workers)
    count = max(count, 1)
    return [_Lane(tuple(tasks[k::count]), per_process) for k in range(count) if tasks[k::count]]


# -- the sweep -----------------------------------------------------------------------------


def _cost(run: RunSpec) -> int:
    """A run's worst-case agent-steps: to start the longest runs of a seed first."""
    env = run.config.env
    return env.n_agents * run.config.episodes * env.max_steps


def _sweep_entry(run: RunSpec) -> dict[str, Any]:
    return {
        "run_id": run.run_id,
        "seed": run.seed,
        "label": run.label,
        "config": run.config.to_dict(),
    }


def _sweep_documents(out_dir: Path, runs: Sequence[RunSpec]) -> dict[Path, dict[str, Any]]:
    """The new content of each experiment's ``sweep.json``: the listed runs plus ``runs``.

    A folder swept before keeps its runs (so more seeds can be added later); a different
    profile in the same folder is a ValueError (the report reads one profile per folder).
    """
    by_experiment: dict[str, list[RunSpec]] = {}
    for run in runs:
        by_experiment.setdefault(run.experiment, []).append(run)
    documents: dict[Path, dict[str, Any]] = {}
    for name, group in by_experiment.items():
        profiles = sorted({run.profile for run in group})
        if len(profiles) > 1:
            raise ValueError(f"runs of experiment {name!r} mix profiles {profiles}")
        profile = profiles[0]
        path = out_dir / name / SWEEP_FILE
        listed: list[dict[str, Any]] = []
        if path.exists():
            old = read_json(path)
            if not isinstance(old, dict) or not isinstance(old.get("runs"), list):
                raise ValueError(f"{path} is not a sweep file (no list of runs)")
            if old.get("profile") != profile:
                raise ValueError(
                    f"{path.parent} holds the {old.get('profile')!r} profile of {name}, not "
                    f"{profile!r}; give this sweep another output folder"
                )
            listed = list(old["runs"])
        known = {entry.get("run_id") for entry in listed}
        listed += [_sweep_entry(run) for run in group if run.run_id not in known]
        experiment = ALL_EXPERIMENTS.get(name)
        documents[path] = {
            "format": SWEEP_FORMAT,
            "experiment": name,
            "profile": profile,
            "description": experiment.description if experiment else "",
            "artefacts": list(experiment.artefacts) if experiment else [],
            "axes": list(group[0].label),
            "runs": listed,
        }
    return documents


def _check_arguments(runs: Sequence[RunSpec], executor: Any, checkpoint_every: Any) -> None:
    for i, run in enumerate(runs):
        if not isinstance(run, RunSpec):
            raise ValueError(f"runs[{i}] must be a RunSpec, got {type(run).__name__}")
    seen: dict[tuple[str, str], int] = {}
    for i, run in enumerate(runs):
        key = (run.experiment, run.run_id)
        if key in seen:
            raise ValueError(
                f"runs[{i}] and runs[{seen[key]}] are the same run "
                f"({run.experiment}/{run.run_id}): every run of a sweep must differ"
            )
        seen[key] = i
    if not callable(getattr(executor, "map_unordered", None)):
        raise ValueError(f"executor must have a map_unordered method, got {executor!r}")
    if checkpoint_every is not None and (
        isinstance(checkpoint_every, bool)
        or not isinstance(checkpoint_every, int)
        or checkpoint_every < 1
    ):
        raise ValueError(
            f"checkpoint_every must be a positive integer or None, got {checkpoint_every!r}"
        )


def run_sweep(
    runs: Sequence[RunSpec],
    out_dir: Path | str,
    *,
    executor: Executor,
    checkpoint_every: int | None = None,
    progress: bool = True,
    progress_interval: float = PLAIN_INTERVAL_S,
    runs_per_process: int = 1,
    tensorboard: Path | str | None = None,
) -> SweepResult:
    """Train every run not finished yet into ``<out_dir>/<experiment>/<run_id>/``.

    Finished runs (``summary.json`` present) are skipped without a worker; the others resume
    from their checkpoints (``checkpoint_every`` episodes apart; None: no checkpoints, an
    interrupted run restarts). Within one seed the runs with the most worst-case agent-steps
    start first, so the last worker does not finish long after the others; seeds go in the
    order given,
    so an interrupted sweep leaves complete, paired seeds behind. ``sweep.json`` is written
    before anything runs — after the executor's ``connect()``, where it has one (Ray), so that
    an unreachable cluster leaves nothing behind. Failing runs are recorded (``error.txt``)
    and reported in the result; Ctrl-C propagates (rerun to continue). Bad arguments →
    ValueError before any write.

    ``runs_per_process`` K > 1: each worker trains its share of the runs K at a time in
    lockstep with one pooled update (:func:`~d2cbrl.lockstep.train_many`; results are
    byte-identical to K = 1). The runs are dealt, in start order, to one lane per worker
    (``executor.workers`` where it has that, else one lane per K runs, e.g. on Ray); a lane's
    runs are reported when the lane ends.

    ``progress``: show the episodes of all runs (a bar on a terminal, else a plain line every
    ``progress_interval`` seconds) and a line per finished run (:mod:`.progress`).

    ``tensorboard``: each run trained writes its per-episode scalars to
    ``<tensorboard>/<experiment>/<run_id>/`` (needs the ``tensorboard`` extra where the
    workers run; ImportError here, before any write, where it is missing).
    """
    runs = list(runs)
    out_dir = Path(out_dir)
    _check_arguments(runs, executor, checkpoint_every)
    if isinstance(runs_per_process, bool) or not isinstance(runs_per_process, int):
        raise ValueError(f"runs_per_process must be a positive integer, got {runs_per_process!r}")
    if runs_per_process < 1:
        raise ValueError(f"runs_per_process must be ≥ 1, got {runs_per_process}")
    boards = None if tensorboard is None else Path(tensorboard)
    if boards is not None:
        require_tensorboard()
    for config in {run.config.env for run in runs}:  # e.g. the pogema package, where it runs
        require_packages(config)
    documents = _sweep_documents(out_dir, runs)  # validates before anything is written
    connect = getattr(executor, "connect", None)
    if callable(connect):
        connect()
    for path, document in documents.items():
        atomic_write_json(path, document)

    outcomes: dict[int, RunOutcome] = {}
    pending: list[int] = []
    for i, run in enumerate(runs):
        run_dir = out_dir / run.experiment / run.run_id
        if (run_dir / "summary.json").exists():
            try:
                summary = read_json(run_dir / "summary.json")
            except ValueError as error:
                outcomes[i] = RunOutcome(run, run_dir, "failed", None, _describe(error))
                continue
            (run_dir / ERROR_FILE).unlink(missing_ok=True)  # stale: the run did finish
            outcomes[i] = RunOutcome(run, run_dir, "skipped", summary)
        else:
            pending.append(i)
    pending, followers = _one_per_run_id(runs, out_dir, pending, outcomes)
    seed_order = {seed: k for k, seed in enumerate(dict.fromkeys(run.seed for run in runs))}
    pending.sort(key=lambda i: (seed_order[runs[i].seed], -_cost(runs[i])))

    label = "sweep " + ", ".join(dict.fromkeys(run.experiment for run in runs))
    shown = SweepProgress(
        runs,
        [out_dir / run.experiment / run.run_id for run in runs],
        {i for i, outcome in outcomes.items() if outcome.status == "skipped"},
        copies={j for waiting in followers.values() for j in waiting},
        label=label,
        enabled=progress,
        interval=progress_interval,
    )
    shown.start()
    for i, outcome in sorted(outcomes.items()):
        if outcome.status == "failed":  # an unreadable summary.json
            shown.done(i, outcome)
    try:
        tasks = [
            _Task(
                i,
                runs[i].config,
                out_dir / runs[i].experiment,
                checkpoint_every,
                None if boards is None else boards / runs[i].experiment,
            )
            for i in pending
        ]
        if runs_per_process == 1:
            workers = (
                1 if isinstance(executor, SerialExecutor) else getattr(executor, "workers", None)
            )
            for done in executor.map_unordered(_execute, tasks):
                i = done.item.position
                outcome = _outcome(runs[i], out_dir, done.result, done.error)
                outcomes[i] = outcome
                if outcome.status == "finished":
                    _record_timing(runs[i], out_dir, done.result, workers)
                shown.done(i, outcome)
                _settle_followers(runs, out_dir, outcome, followers.get(i, ()), outcomes, shown)
        else:
            lanes = _lanes(tasks, runs_per_process, getattr(executor, "workers", None))
            for lane_done in executor.map_unordered(_execute_lane, lanes):
                lane_results: list[_TaskResult | None] = list(lane_done.result or [])
                if not lane_results:  # the worker itself died: every run of the lane failed
                    lane_results = [None] * len(lane_done.item.tasks)
                for task, result in zip(lane_done.item.tasks, lane_results, strict=True):
                    i = task.position
                    outcome = _outcome(runs[i], out_dir, result, lane_done.error)
                    outcomes[i] = outcome
                    shown.done(i, outcome)
                    _settle_followers(runs, out_dir, outcome, followers.get(i, ()), outcomes, shown)
    finally:
        shown.close()
    return SweepResult(out_dir, tuple(outcomes[i] for i in range(len(runs))))


def _one_per_run_id(
    runs: Sequence[RunSpec], out_dir: Path, pending: list[int], outcomes: dict[int, RunOutcome]
) -> tuple[list[int], dict[int, list[int]]]:
    """The pending runs to train — one per run id — and, per run trained, the pending runs of
    other experiments with its run id (copied from it when it finishes). A pending run whose
    run id finished in another experiment's folder is copied from there now (``"skipped"``:
    it had finished before)."""
    finished: dict[str, Path] = {}
    for i, outcome in outcomes.items():
        if outcome.status == "skipped":
            finished.setdefault(runs[i].run_id, outcome.run_dir)
    trained: dict[str, int] = {}
    followers: dict[int, list[int]] = {}
    to_train: list[int] = []
    for i in pending:
        run = runs[i]
        run_dir = out_dir / run.experiment / run.run_id
        source = finished.get(run.run_id)
        if source is not None:
            try:
                summary = _copy_run(source, run_dir)
                outcomes[i] = RunOutcome(run, run_dir, "skipped", summary, copied_from=source)
                continue
            except (OSError, ValueError, RunFolderInUse):
                pass  # train it here instead
        if run.run_id in trained:
            followers.setdefault(trained[run.run_id], []).append(i)
        else:
            trained[run.run_id] = i
            to_train.append(i)
    return to_train, followers


def _copy_run(source: Path, run_dir: Path) -> dict[str, Any]:
    """Copy a finished run's files from ``source`` into ``run_dir`` (the same run id, another
    experiment), ``summary.json`` last — its presence marks the copy finished; its summary."""
    names = [RUN_CONFIG, episodes_file(source).name, RUN_MODEL]
    summary = read_json(source / RUN_SUMMARY)
    run_dir.mkdir(parents=True, exist_ok=True)
    with run_folder_lock(run_dir, timeout=0, log=lambda _: None):
        for name in names:
            if (source / name).is_file():
                atomic_write_bytes(run_dir / name, (source / name).read_bytes())
        atomic_write_bytes(run_dir / RUN_SUMMARY, (source / RUN_SUMMARY).read_bytes())
        (run_dir / CHECKPOINT_FILE).unlink(missing_ok=True)  # of an earlier, unfinished try
        (run_dir / ERROR_FILE).unlink(missing_ok=True)
    return dict(summary)


def _settle_followers(
    runs: Sequence[RunSpec],
    out_dir: Path,
    outcome: RunOutcome,
    waiting: Sequence[int],
    outcomes: dict[int, RunOutcome],
    shown: SweepProgress,
) -> None:
    """The runs that waited for ``outcome``'s run (the same run id in other experiments): a
    copy of it when it finished, its failure when it failed."""
    for j in waiting:
        run = runs[j]
        run_dir = out_dir / run.experiment / run.run_id
        error = outcome.error
        if outcome.status != "failed":
            try:
                summary = _copy_run(outcome.run_dir, run_dir)
            except (OSError, ValueError, RunFolderInUse) as copy_error:
                error = f"not copied from {outcome.run_dir}: {_describe(copy_error)}"
            else:
                outcomes[j] = RunOutcome(
                    run, run_dir, "finished", summary, copied_from=outcome.run_dir
                )
                shown.done(j, outcomes[j])
                continue
        else:
            error = f"the same run in {outcome.run.experiment} failed: {error}"
        outcomes[j] = RunOutcome(run, run_dir, "failed", None, error)
        shown.done(j, outcomes[j])


def _record_timing(
    run: RunSpec, out_dir: Path, result: _TaskResult | None, workers: int | None
) -> None:
    """Append the finished run's times to its experiment's ``timings.csv`` (:mod:`d2cbrl.timings`)
    when this worker trained some of it; the machine and commit are the worker's own."""
    if result is None or result.trained_from is None or result.cpu_seconds is None:
        return
    if result.trained_from >= run.config.episodes:
        return  # it had finished before this worker opened it: nothing was timed
    row = {
        "run_id": run.run_id,
        "algo": run.config.algo,
        "seed": run.seed,
        "first_episode": result.trained_from,
        "episodes": run.config.episodes,
        "wall_s": round(result.seconds, 1),
        "cpu_s": round(result.cpu_seconds, 1),
        "workers": workers,
        "machine": result.machine,
        "finished_at": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "git_commit": result.git_commit,
    }
    try:
        timings.append_timing(out_dir / run.experiment, row)
    except (OSError, ValueError) as error:  # the run's own files are written: say so, go on
        print(
            f"warning: {run.experiment}/{run.run_id} finished, its time not recorded: {error}",
            file=sys.stderr,
        )


def _outcome(
    run: RunSpec, out_dir: Path, result: _TaskResult | None, error: BaseException | None
) -> RunOutcome:
    run_dir = out_dir / run.experiment / run.run_id
    if result is None:  # the worker itself failed (died, lost its node): record it here
        assert error is not None
        try:
            with run_folder_lock(run_dir, timeout=0, log=lambda _: None):
                _record_error(run_dir, error)
        except RunFolderInUse:
            pass  # a process writes the run again (a retry): it reports for itself
        return RunOutcome(run, run_dir, "failed", None, _describe(error))
    if result.error is not None:
        return RunOutcome(run, run_dir, "failed", None, result.error, result.seconds)
    return RunOutcome(run, run_dir, "finished", result.summary, None, result.seconds)
