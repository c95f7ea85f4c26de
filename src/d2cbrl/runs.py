"""A run's identity and its folder (docs/design.md#run-folder): random streams, config.json,
checkpoints, results.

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

import importlib.metadata
import platform
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from d2cbrl import episodes, kernels
from d2cbrl.checkpoint import load_checkpoint, save_checkpoint
from d2cbrl.config import TrainConfig
from d2cbrl.io import atomic_write_json, read_json
from d2cbrl.learners import Learner, make_learner
from d2cbrl.provenance import source_commit, source_diff_sha256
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
