"""A results folder as pandas tables: where every researcher's own analysis starts.

>>> from d2cbrl import results
>>> episodes = results.load("results")          # doctest: +SKIP
>>> episodes.groupby(["experiment", "algo", "seed"])["success"].mean()   # doctest: +SKIP
>>> results.summaries("results")                # doctest: +SKIP

A *run folder* is any folder below the given one that holds ``config.json`` (found at any
depth); its *experiment* is the name of the folder above it; it is *finished* once it holds
``summary.json``. Only finished runs are loaded (an unfinished run's ``episodes.csv`` is still
growing). A finished run whose ``config.json``, ``summary.json`` or episode table
(``episodes.csv`` or ``episodes.csv.gz``) cannot be read — unparsable, truncated, written by
another version — is skipped with a :class:`ResultsWarning` naming the file and why.

Both tables identify a run by ``experiment``, ``run_id``, ``algo``, ``seed`` and the config
fields that vary across the runs loaded, as dotted names (``env.global_coords``,
``cbr.delta_zero``). Reads result files only: no torch, no training code.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from pathlib import Path
from typing import Any, NamedTuple

import pandas as pd

from d2cbrl.config import TrainConfig
from d2cbrl.episodes import (
    ADDED_COLUMNS,
    EPISODE_COLUMNS,
    FLOAT_COLUMNS,
    Episodes,
    episodes_file,
    read_table,
)
from d2cbrl.io import read_json

__all__ = [
    "ID_COLUMNS",
    "ResultsWarning",
    "RunFolder",
    "Scan",
    "config_fields",
    "flatten",
    "load",
    "read_run",
    "scan",
    "summaries",
]

#: The columns that identify a run in :func:`load` and :func:`summaries`, first.
ID_COLUMNS: tuple[str, ...] = ("experiment", "run_id", "algo", "seed")


class ResultsWarning(UserWarning):
    """A run folder was skipped because one of its files cannot be read."""


@dataclasses.dataclass(frozen=True)
class RunFolder:
    """One finished run as read from its folder: validated config, summary and episodes."""

    path: Path
    experiment: str  # the name of the folder above the run folder
    run_id: str
    config: TrainConfig
    summary: dict[str, Any]
    episodes: Episodes | None  # None when read with ``episodes=False``

    @property
    def seed(self) -> int:
        """The run's seed."""
        return self.config.seed

    @property
    def table(self) -> Episodes:
        """The episode table (read with ``episodes=True``, the default)."""
        if self.episodes is None:
            raise ValueError(f"{self.path}: its episodes were not read")
        return self.episodes

    def value(self, key: str) -> float | None:
        """A finite number from ``summary.json`` (None when missing, null or not finite)."""
        raw = self.summary.get(key)
        if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(raw):
            return None
        return float(raw)


class Scan(NamedTuple):
    """What :func:`scan` found below a folder, every list sorted by path."""

    runs: tuple[RunFolder, ...]  # finished and readable
    unfinished: tuple[Path, ...]  # run folders without summary.json
    unreadable: tuple[tuple[Path, str], ...]  # (run folder, why: names the file)


def _read_config(path: Path) -> tuple[str, TrainConfig]:
    stored = read_json(path)
    if not isinstance(stored, dict) or not isinstance(stored.get("config"), dict):
        raise ValueError(f"{path} has no 'config' object")
    try:
        config = TrainConfig.from_dict(stored["config"])
    except ValueError as error:
        versions = stored.get("versions")
        version = versions.get("d2cbrl") if isinstance(versions, dict) else None
        by = f"d2cbrl {version}" if version else "an unknown version"
        raise ValueError(f"{path}: {error} (written by {by}?)") from None
    run_id = stored.get("run_id")
    return (run_id if isinstance(run_id, str) else path.parent.name), config


def read_run(path: str | Path, *, episodes: bool = True) -> RunFolder:
    """Read one finished run folder (a ValueError naming the file when one is malformed)."""
    folder = Path(path)
    run_id, config = _read_config(folder / "config.json")
    summary = read_json(folder / "summary.json")
    if not isinstance(summary, dict):
        raise ValueError(f"{folder / 'summary.json'} must hold a JSON object")
    table = read_table(episodes_file(folder)) if episodes else None
    return RunFolder(folder, folder.parent.name, run_id, config, summary, table)


def scan(results_dir: str | Path, *, episodes: bool = True) -> Scan:
    """Every run folder below ``results_dir`` (or ``results_dir`` itself), read.

    ``episodes=False`` reads no episode table. Raises a ValueError when ``results_dir`` is
    not a folder; never for a bad run folder, which is listed in ``unreadable``.
    """
    root = Path(results_dir)
    if not root.is_dir():
        raise ValueError(f"results folder {root} does not exist (or is not a folder)")
    runs: list[RunFolder] = []
    unfinished: list[Path] = []
    unreadable: list[tuple[Path, str]] = []
    for folder in sorted(p.parent for p in root.rglob("config.json") if p.is_file()):
        if not (folder / "summary.json").is_file():
            unfinished.append(folder)
            continue
        try:
            runs.append(read_run(folder, episodes=episodes))
        except ValueError as error:
            unreadable.append((folder, str(error)))
    return Scan(tuple(runs), tuple(unfinished), tuple(unreadable))


def flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested config dict as dotted leaves: ``{"env.grid_size": 30, …}``."""
    out: dict[str, Any] = {}
    for name, value in data.items():
        if isinstance(value, dict):
            out.update(flatten(value, f"{prefix}{name}."))
        else:
            out[f"{prefix}{name}"] = value
    return out


def config_fields(configs: list[TrainConfig]) -> list[str]:
    """The dotted config fields whose values differ between ``configs`` (declaration order),
    ``algo`` and ``seed`` left out (they are always columns)."""
    leaves = [flatten(c.to_dict()) for c in configs]
    if not leaves:
        return []
    return [
        name
        for name in leaves[0]
        if name not in ("algo", "seed") and len({json.dumps(d[name]) for d in leaves}) > 1
    ]


def _ids(runs: tuple[RunFolder, ...]) -> list[dict[str, Any]]:
    varying = config_fields([run.config for run in runs])
    ids = []
    for run in runs:
        leaves = flatten(run.config.to_dict())
        ids.append(
            {
                "experiment": run.experiment,
                "run_id": run.run_id,
                "algo": run.config.algo,
                "seed": run.seed,
                **{name: leaves[name] for name in varying},
            }
        )
    return ids


def _warn(found: Scan) -> None:
    for folder, why in found.unreadable:
        warnings.warn(f"skipped run {folder}: {why}", ResultsWarning, stacklevel=3)


def load(results_dir: str | Path) -> pd.DataFrame:
    """One tidy row per (finished run, episode, agent): the run's identifying columns
    (:data:`ID_COLUMNS` and the varying config fields), then every column of
    :data:`~d2cbrl.episodes.EPISODE_COLUMNS`. A column that a run's file predates
    (``case_collisions``, ``team_case_base_size``) is ``<NA>`` for its rows, never a guess.
    """
    found = scan(results_dir)
    _warn(found)
    if not found.runs:
        return pd.DataFrame(columns=[*ID_COLUMNS, *EPISODE_COLUMNS])
    ids = _ids(found.runs)
    table = pd.concat(
        [
            pd.DataFrame({name: run.table[name] for name in run.table}).assign(**run_ids)
            for run_ids, run in zip(ids, found.runs, strict=True)
        ],
        ignore_index=True,
    )
    for name in sorted(ADDED_COLUMNS):  # absent from older files: NA, never invented
        dtype = "Float64" if name in FLOAT_COLUMNS else "Int64"  # nullable: NA where absent
        column = table[name] if name in table else pd.Series(pd.NA, table.index)
        table[name] = column.astype(dtype)
    return table[[*ids[0], *EPISODE_COLUMNS]]


def summaries(results_dir: str | Path) -> pd.DataFrame:
    """One row per finished run: its identifying columns (as in :func:`load`), then every key
    of its ``summary.json`` (missing keys: NaN; per-agent lists as lists). Reads no episode
    table."""
    found = scan(results_dir, episodes=False)
    _warn(found)
    rows = [{**ids, **run.summary} for ids, run in zip(_ids(found.runs), found.runs, strict=True)]
    return pd.DataFrame(rows) if rows else pd.DataFrame(columns=list(ID_COLUMNS))
