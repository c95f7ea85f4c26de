"""A run's identity and its folder (DESIGN §5): random streams, config.json, checkpoints, results.

``<out_dir>/<run_id>/`` holds::

    config.json     validated config, run id, package versions (written first)
    episodes.csv    one row per agent and episode (grows as the run goes)
    checkpoint.pt   everything needed to continue (every K episodes; removed at the end)
    model.pt        the final learner state (for ``d2cbrl render``)
    summary.json    the paper's metrics, written last: its presence = finished

Checkpoints hold tensors and plain values only (:mod:`d2cbrl.checkpoint`,
``torch.load(weights_only=True)``).
"""

from __future__ import annotations

import functools
import importlib.metadata
import platform
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from d2cbrl import episodes
from d2cbrl.checkpoint import load_checkpoint, save_checkpoint
from d2cbrl.config import TrainConfig
from d2cbrl.io import atomic_write_json, read_json
from d2cbrl.learners import Learner, make_learner
from d2cbrl.timings import machine_name

CHECKPOINT_FORMAT = 2  # 2: episode rows with case_collisions and team_case_base_size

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


@functools.cache
def source_commit() -> str | None:
    """The git commit of the d2cbrl source that is running, with ``+dirty`` if its tracked
    files differ from that commit; None outside a git checkout (e.g. an installed wheel).

    Read once per process, at its first call (a sweep worker's is when it starts its first run,
    right after it imported the code): a commit made in the checkout while a long sweep runs
    is not the code its running processes imported, and must not be recorded as theirs."""
    source = Path(__file__).resolve().parent

    def git(*args: str) -> str:
        done = subprocess.run(
            ["git", *args], cwd=source, capture_output=True, text=True, timeout=10, check=True
        )
        return done.stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no", "--", str(source))
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{commit}+dirty" if dirty else commit


def machine() -> dict[str, str]:
    """The facts of this machine that a run's float results depend on: the CPU model and the
    instruction set torch's CPU kernels dispatch to (``AVX2``, ``AVX512``, …). The same seed
    gives byte-identical results on machines that agree here (and in thread count); an
    AVX-512 machine rounds differently from an AVX2 one, and runs diverge after a few episodes
    (README, "Reproducibility")."""
    return {"cpu": machine_name(), "torch_cpu_capability": torch.backends.cpu.get_cpu_capability()}


def write_config(run_dir: Path, config: TrainConfig) -> None:
    """``config.json``: the validated config, its run id, the package versions, the git
    commit of the source that produced the run and the :func:`machine` it ran on (at its last
    start or resume)."""
    atomic_write_json(
        run_dir / "config.json",
        {
            "run_id": config.run_id(),
            "config": config.to_dict(),
            "versions": package_versions(),
            "git_commit": source_commit(),
            "machine": machine(),
        },
    )


def _state(
    config: TrainConfig, learner: Learner, next_episode: int, rows: EpisodeRows
) -> dict[str, Any]:
    return {
        "format": CHECKPOINT_FORMAT,
        "run_id": config.run_id(),
        "next_episode": next_episode,
        "learner": learner.state_dict(),
        "rows": [[row[c] for c in episodes.EPISODE_COLUMNS] for row in rows],
    }


def save_run_state(
    path: Path, config: TrainConfig, learner: Learner, next_episode: int, rows: EpisodeRows
) -> None:
    """A checkpoint (or, with no rows, the final ``model.pt``) of the run at an episode boundary."""
    save_checkpoint(path, _state(config, learner, next_episode, rows))


def restore_run_state(path: Path, config: TrainConfig, learner: Learner) -> tuple[int, EpisodeRows]:
    """Load a checkpoint into ``learner``; returns (episode to continue from, rows so far)."""
    state = load_checkpoint(path)
    if state.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{path}: unsupported checkpoint format {state.get('format')!r}")
    if state.get("run_id") != config.run_id():
        raise ValueError(f"{path} belongs to run {state.get('run_id')!r}, not {config.run_id()!r}")
    next_episode = state["next_episode"]
    if not isinstance(next_episode, int) or not 0 <= next_episode <= config.episodes:
        raise ValueError(f"{path}: invalid next_episode {next_episode!r}")
    learner.load_state_dict(state["learner"])
    rows = [dict(zip(episodes.EPISODE_COLUMNS, values, strict=True)) for values in state["rows"]]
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
