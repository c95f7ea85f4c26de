"""A run's identity and its folder (docs/design.md#run-folder): random streams, config.json,
checkpoints, results.

``<out_dir>/<run_id>/`` (:class:`RunFolder`, as training keeps it) holds::

    config.json     validated config, run id, package versions (written first)
    episodes.csv    one row per agent and episode (grows as the run goes)
    checkpoint.pt   everything needed to continue (every K episodes; removed at the end)
    model.pt        the final learner state (for ``d2cbrl render``)
    summary.json    the paper's metrics, written last: its presence = finished

Checkpoints hold tensors and plain values only (:mod:`d2cbrl.checkpoint`,
``torch.load(weights_only=True)``).
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import platform
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from d2cbrl import episodes, kernels
from d2cbrl.checkpoint import load_checkpoint, save_checkpoint
from d2cbrl.config import TrainConfig
from d2cbrl.env import require_packages
from d2cbrl.io import atomic_write_json, read_json, run_folder_lock
from d2cbrl.learners import Learner, make_learner
from d2cbrl.monitor import require_tensorboard
from d2cbrl.provenance import source_commit, source_diff_sha256
from d2cbrl.rl.device import resolve_device
from d2cbrl.timings import machine_name

CHECKPOINT_FORMAT = 3  # 3: episode rows with their columns named; 2: rows in SCHEMAS[1] order
_ROWS_OF_FORMAT = {2: episodes.SCHEMAS[1]}  # older formats: the columns their rows hold

EpisodeRows = list[dict[str, int | float]]


@dataclass(frozen=True)
class TrainResult:
    """What one run produced."""

    config: TrainConfig
    run_id: str
    episodes: EpisodeRows  # one row per agent and episode (episodes.EPISODE_COLUMNS)
    summary: dict[str, Any]  # metrics.summarize(episodes)
    run_dir: Path | None = None
    # The episode this call began training at: 0 for a fresh run, a checkpoint's episode
    # for a resumed one, ``config.episodes`` for a run that had finished before (nothing trained).
    trained_from: int = 0


def run_streams(seed: int) -> tuple[int, np.random.SeedSequence]:
    """One ``SeedSequence`` per run → (environment seed, learner seed sequence).

    The environment seed depends on ``seed`` alone, so every algorithm run with one seed meets
    the same layouts (paired comparisons).
    """
    env_seeds, learner_seeds = np.random.SeedSequence(seed).spawn(2)
    return int(env_seeds.generate_state(1, np.uint32)[0]), learner_seeds


def package_versions() -> dict[str, str]:
    """Versions that matter for reproducing a run."""
    versions = {"python": platform.python_version()}
    for name in ("d2cbrl", "torch", "numpy", "pettingzoo", "gymnasium"):
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = "unknown"
    return versions


def machine() -> dict[str, str]:
    """The facts of this machine that a run's float results depend on: the CPU model and the
    instruction set torch's CPU kernels dispatch to (``AVX2``, ``AVX512``, …; pinned to AVX2
    unless the run asked for native kernels, :mod:`d2cbrl.kernels`)."""
    return {"cpu": machine_name(), "torch_cpu_capability": torch.backends.cpu.get_cpu_capability()}


def segment(first_episode: int, kernels_in_force: dict[str, Any]) -> dict[str, Any]:
    """One start or resume of a run: the first episode it trained, the source commit (and the
    diff's hash when the tree was dirty), the machine and the kernels in force."""
    entry: dict[str, Any] = {
        "first_episode": first_episode,
        "git_commit": source_commit(),
        "machine": machine(),
        "kernels": kernels_in_force,
    }
    diff = source_diff_sha256()
    if diff is not None:
        entry["source_diff_sha256"] = diff
    return entry


def _earlier_segments(run_dir: Path, first_episode: int) -> list[dict[str, Any]]:
    """The segments of the episodes before ``first_episode``, from the run's ``config.json``
    (none for a fresh start). A ``config.json`` written before segments were recorded gives
    one entry with its commit and machine and ``first_episode`` None: the episodes before
    the resume ran there, from an episode it did not record."""
    path = run_dir / "config.json"
    if first_episode == 0 or not path.exists():
        return []
    stored = read_json(path)
    if "segments" not in stored:
        return [
            {
                "first_episode": None,
                "git_commit": stored.get("git_commit"),
                "machine": stored.get("machine"),
            }
        ]
    return [
        s
        for s in stored["segments"]
        if s.get("first_episode") is None or s["first_episode"] < first_episode
    ]


def write_config(
    run_dir: Path,
    config: TrainConfig,
    first_episode: int = 0,
    kernels_in_force: dict[str, Any] | None = None,
) -> None:
    """``config.json``: the validated config, its run id, the package versions, and the
    ``segments`` the run was trained in — one per start or resume (:func:`segment`), so that
    a run made in pieces names every commit, machine and kernel setting it ran on. The top
    level repeats the last segment's ``git_commit``, ``machine`` and ``kernels``."""
    if kernels_in_force is None:
        kernels_in_force = kernels.record(config.native_kernels)
    latest = segment(first_episode, kernels_in_force)
    atomic_write_json(
        run_dir / "config.json",
        {
            "run_id": config.run_id(),
            "config": config.to_dict(),
            "versions": package_versions(),
            "git_commit": latest["git_commit"],
            "machine": latest["machine"],
            "kernels": kernels_in_force,
            "segments": [*_earlier_segments(run_dir, first_episode), latest],
        },
    )


def _state(
    config: TrainConfig, learner: Learner, next_episode: int, rows: EpisodeRows
) -> dict[str, Any]:
    columns = run_schema(rows)
    return {
        "format": CHECKPOINT_FORMAT,
        "run_id": config.run_id(),
        "next_episode": next_episode,
        "learner": learner.state_dict(),
        "columns": list(columns),
        "rows": [[row[c] for c in columns] for row in rows],
    }


def run_schema(rows: EpisodeRows) -> tuple[str, ...]:
    """The columns of a run's episode table: those of its first row (a run resumed under code
    with more columns keeps the schema it began with), :data:`~d2cbrl.episodes.EPISODE_COLUMNS`
    before it has rows."""
    return tuple(rows[0]) if rows else episodes.EPISODE_COLUMNS


def save_run_state(
    path: Path, config: TrainConfig, learner: Learner, next_episode: int, rows: EpisodeRows
) -> None:
    """A checkpoint (or, with no rows, the final ``model.pt``) of the run at an episode boundary."""
    save_checkpoint(path, _state(config, learner, next_episode, rows))


def restore_run_state(path: Path, config: TrainConfig, learner: Learner) -> tuple[int, EpisodeRows]:
    """Load a checkpoint into ``learner``; returns (episode to continue from, rows so far)."""
    state = load_checkpoint(path)
    form = state.get("format")
    if form != CHECKPOINT_FORMAT and form not in _ROWS_OF_FORMAT:
        raise ValueError(f"{path}: unsupported checkpoint format {form!r}")
    if state.get("run_id") != config.run_id():
        raise ValueError(f"{path} belongs to run {state.get('run_id')!r}, not {config.run_id()!r}")
    next_episode = state["next_episode"]
    if not isinstance(next_episode, int) or not 0 <= next_episode <= config.episodes:
        raise ValueError(f"{path}: invalid next_episode {next_episode!r}")
    learner.load_state_dict(state["learner"])
    columns = tuple(state["columns"]) if form == CHECKPOINT_FORMAT else _ROWS_OF_FORMAT[form]
    if columns not in episodes.SCHEMAS:
        raise ValueError(f"{path}: its rows' columns {list(columns)} are no episode-table schema")
    rows = [dict(zip(columns, values, strict=True)) for values in state["rows"]]
    return next_episode, rows


def read_config(run_dir: Path) -> TrainConfig:
    """The config stored in a run folder's ``config.json``."""
    if not (run_dir / "config.json").exists():
        raise ValueError(f"{run_dir} is not a run folder (it has no config.json)")
    return TrainConfig.from_dict(read_json(run_dir / "config.json")["config"])


def load_result(run_dir: Path | str) -> TrainResult:
    """The stored result of a finished run folder."""
    run_dir = Path(run_dir)
    config = read_config(run_dir)
    rows = episodes.read_episodes_csv(episodes.episodes_file(run_dir))
    summary = read_json(run_dir / "summary.json")
    return TrainResult(config, config.run_id(), rows, summary, run_dir, config.episodes)


def load_learner(run_dir: Path | str) -> tuple[TrainConfig, Learner]:
    """The final learner of a finished run (for rendering its policy), on the CPU whatever
    device trained it: acting needs no GPU, and ``model.pt`` holds CPU tensors."""
    run_dir = Path(run_dir)
    config = read_config(run_dir)
    model = run_dir / "model.pt"
    if not model.exists():
        raise ValueError(f"{run_dir} has no model.pt: the run has not finished")
    state = load_checkpoint(model)
    _, learner_seeds = run_streams(config.seed)
    learner = make_learner(config.replace(device="cpu"), learner_seeds)
    learner.load_state_dict(state["learner"])
    return config, learner


def check_run_options(
    out_dir: Path | str | None, checkpoint_every: int | None, resume: bool, threads: int | None
) -> None:
    """ValueError naming the option of training that is invalid: ``checkpoint_every`` or
    ``resume`` (also without a run folder), ``threads``."""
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


def prepare_process(
    configs: Sequence[TrainConfig], threads: int | None, *, tensorboard: bool
) -> None:
    """Before anything is written: the tensorboard package (if asked for), the pogema package
    (for a config on POGEMA's maps), the CPU kernels torch runs (one setting for the process),
    the thread count, a device for each config (one this machine lacks fails here)."""
    if tensorboard:
        require_tensorboard()
    for config in configs:
        require_packages(config.env)
    if len({config.native_kernels for config in configs}) > 1:
        raise ValueError("configs of train_many share one process: mixed native_kernels")
    if configs:  # other kernels than asked for: fail before writing
        kernels.check(configs[0].native_kernels)
    if threads is not None:
        torch.set_num_threads(threads)
    for config in configs:
        resolve_device(config.device)


class RunFolder:
    """The folder ``<out_dir>/<run_id>/`` of one run as it trains (the files above); with
    ``out_dir=None`` no folder, and every method but :meth:`start` does nothing.

    Use as a context manager: it holds the folder's lock (:func:`~d2cbrl.io.run_folder_lock`,
    one writer per folder; a second one waits) until the block ends. A checkpoint is written
    after every ``checkpoint_every`` episodes (none after the last); with ``resume`` the run
    continues from its checkpoint, if it has one.
    """

    def __init__(
        self,
        out_dir: Path | str | None,
        config: TrainConfig,
        *,
        checkpoint_every: int | None = None,
        resume: bool = False,
    ) -> None:
        self.config = config
        self.path = None if out_dir is None else Path(out_dir) / config.run_id()
        self.checkpoint_every = checkpoint_every
        self.resume = resume
        self._lock = contextlib.ExitStack()

    def __enter__(self) -> RunFolder:
        self._lock.enter_context(run_folder_lock(self.path))
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._lock.close()

    @property
    def finished(self) -> bool:
        """Whether the run had finished before (its ``summary.json`` exists)."""
        return self.path is not None and (self.path / "summary.json").exists()

    def result(self) -> TrainResult:
        """The stored result of the finished run."""
        if self.path is None:
            raise ValueError("a run without a folder has no stored result")
        return load_result(self.path)

    def start(self, learner: Learner) -> tuple[int, EpisodeRows]:
        """(The episode the run begins at, its rows so far): 0 and none, or — with ``resume``
        and a checkpoint — the checkpoint's, loaded into ``learner``. Writes ``config.json``
        and the ``episodes.csv`` of those rows."""
        if self.path is None:
            return 0, []
        start, rows = 0, EpisodeRows()
        checkpoint = self.path / "checkpoint.pt"
        if self.resume and checkpoint.exists():
            start, rows = restore_run_state(checkpoint, self.config, learner)
        write_config(self.path, self.config, start)
        episodes.write_episodes_csv(rows, self.path / "episodes.csv")
        return start, rows

    def record(
        self, episode: int, episode_rows: EpisodeRows, learner: Learner, rows: EpisodeRows
    ) -> None:
        """Episode ``episode`` ended: append its rows to ``episodes.csv``, and checkpoint the
        run when one is due. ``rows``: all rows so far, this episode's included."""
        if self.path is None:
            return
        episodes.append_episode_rows(episode_rows, self.path / "episodes.csv")
        done = episode + 1
        every = self.checkpoint_every
        if every is not None and done % every == 0 and done < self.config.episodes:
            save_run_state(self.path / "checkpoint.pt", self.config, learner, done, rows)

    def finish(self, learner: Learner, rows: EpisodeRows, summary: dict[str, Any]) -> None:
        """The run ended: ``model.pt``, the whole ``episodes.csv``, then ``summary.json``
        (which marks it finished); the checkpoint is removed."""
        if self.path is None:
            return
        save_run_state(self.path / "model.pt", self.config, learner, self.config.episodes, [])
        episodes.write_episodes_csv(rows, self.path / "episodes.csv")
        atomic_write_json(self.path / "summary.json", summary)  # last: marks the run finished
        (self.path / "checkpoint.pt").unlink(missing_ok=True)
