"""A results folder's runs (read by :func:`d2cbrl.results.scan`), grouped into conditions,
grouped into experiments.

The layout (docs/design.md#run-folder); run folders are found at any depth, and an experiment is the
folder
that holds run folders, so ``<results>`` may also be one experiment folder itself (e.g. the
``--out`` folder of several ``d2cbrl train`` runs)::

    <results>/<experiment>/sweep.json            optional: {"experiment", "profile", "runs"}
    <results>/<experiment>/<run_id>/config.json  {"run_id", "config", "versions"}
    <results>/<experiment>/<run_id>/episodes.csv one row per agent and episode (or .csv.gz)
    <results>/<experiment>/<run_id>/summary.json present only once the run finished

Runs are grouped from their own ``config.json``, never from ``sweep.json``, so a partially
finished or hand-made folder reports too. A *condition* is every setting of the config except
the seed: its runs are the seeds that the tables and figures aggregate over. A run folder
without ``summary.json`` is unfinished and skipped (and counted); a finished run whose files
cannot be read is skipped with the file and the reason.
"""

from __future__ import annotations

import dataclasses
import json
from collections import Counter
from collections.abc import Iterable
from pathlib import Path
from typing import Any, NamedTuple

from d2cbrl.config import ALGORITHMS, TrainConfig
from d2cbrl.io import read_json
from d2cbrl.results import RunFolder as Run
from d2cbrl.results import flatten, scan

__all__ = [
    "ALGO_LABELS",
    "Condition",
    "ConditionKey",
    "ExperimentResults",
    "Run",
    "algo_label",
    "load_experiment",
    "load_results",
]

# Run = d2cbrl.results.RunFolder: one finished run (config, summary.json, episode table).

#: Display names of the algorithms, as the paper writes them (and of the two sharing
#: baselines beyond the paper, docs/design.md#other-sharing-learners).
ALGO_LABELS: dict[str, str] = {
    "idqn": "IDQN",
    "dqn_sh_cbr": "DQN_Sh(CBR)",
    "d2cbrl": "D²CBRL-DQN",
    "shared_replay": "Shared replay",
    "param_sharing": "Parameter sharing",
}


def algo_label(algo: str, sharing: bool = True) -> str:
    """The paper's name of an algorithm; D²CBRL-DQN without its channel says so."""
    label = ALGO_LABELS.get(algo, algo)
    return label if sharing else f"{label} (no sharing)"


class ConditionKey(NamedTuple):
    """The config fields that the paper's experiments vary (and the report sorts by)."""

    algo: str
    sharing: bool
    global_coords: bool
    n_agents: int
    grid_size: int
    delta_zero: float

    @classmethod
    def of(cls, config: TrainConfig) -> ConditionKey:
        """The key of one run's config."""
        return cls(
            algo=config.algo,
            sharing=config.sharing,
            global_coords=config.env.global_coords,
            n_agents=config.env.n_agents,
            grid_size=config.env.grid_size,
            delta_zero=config.cbr.delta_zero,
        )

    def sort_key(self) -> tuple[Any, ...]:
        """Paper order: IDQN, DQN_Sh(CBR), D²CBRL-DQN; sharing before no sharing; then by value."""
        rank = ALGORITHMS.index(self.algo) if self.algo in ALGORITHMS else len(ALGORITHMS)
        return (
            rank,
            not self.sharing,
            self.global_coords,
            self.n_agents,
            self.grid_size,
            self.delta_zero,
        )


# How each varying key field is written in a label.
_KEY_FIELD_LABELS = {
    "global_coords": lambda v: "coords" if v else "no coords",
    "n_agents": lambda v: f"N={v}",
    "grid_size": lambda v: f"G={v}",
    "delta_zero": lambda v: f"δ⁰={v:g}",
}


@dataclasses.dataclass(frozen=True)
class Condition:
    """All seeds of one setting: the runs whose configs differ only in ``seed``."""

    uid: str  # canonical JSON of the config without its seed: stable across folders
    key: ConditionKey
    label: str
    runs: tuple[Run, ...]  # sorted by seed

    @property
    def seeds(self) -> tuple[int, ...]:
        """The seeds of the runs, ascending."""
        return tuple(run.seed for run in self.runs)

    @property
    def config(self) -> TrainConfig:
        """The shared config (that of the first seed)."""
        return self.runs[0].config


@dataclasses.dataclass(frozen=True)
class ExperimentResults:
    """One experiment folder: its finished runs grouped into conditions, and what was skipped."""

    name: str  # the experiment id ("exp1-coords", …): sweep.json's, else the folder's name
    path: Path
    profile: str | None  # from sweep.json, when there is one
    conditions: tuple[Condition, ...]  # in ConditionKey.sort_key order
    unfinished: tuple[str, ...]  # run folders without summary.json
    unreadable: tuple[tuple[str, str], ...]  # (run folder, why) for finished runs not readable
    not_started: int  # runs listed in sweep.json without a folder (0 without sweep.json)

    @property
    def n_finished(self) -> int:
        """Number of finished runs read."""
        return sum(len(c.runs) for c in self.conditions)

    @property
    def seeds(self) -> tuple[int, ...]:
        """Every seed that appears in a finished run, ascending."""
        return tuple(sorted({seed for c in self.conditions for seed in c.seeds}))


def _condition_uid(config: TrainConfig) -> str:
    data = config.to_dict()
    del data["seed"]
    if not data["native_kernels"]:  # joined the config after the reports were published: at
        del data["native_kernels"]  # its default it keeps every condition's uid (and bootstrap)
    return json.dumps(data, sort_keys=True, separators=(",", ":"))


def _labels(keys: list[ConditionKey], uids: list[str]) -> list[str]:
    """Algorithm name, plus the key fields that vary across the experiment, plus (only where
    two conditions would still read the same) the other config fields in which they differ."""
    varying = [name for name in _KEY_FIELD_LABELS if len({getattr(k, name) for k in keys}) > 1]
    labels = []
    for key in keys:
        parts = [algo_label(key.algo, key.sharing)]
        parts += [_KEY_FIELD_LABELS[name](getattr(key, name)) for name in varying]
        labels.append(", ".join(parts))
    for label in sorted(set(labels)):
        same = [i for i, other in enumerate(labels) if other == label]
        if len(same) < 2:
            continue
        leaves = [flatten(json.loads(uids[i])) for i in same]
        differing = sorted(f for f in leaves[0] if len({json.dumps(d[f]) for d in leaves}) > 1)
        usual = _majority_values(leaves, differing)
        named = [", ".join([label, *(f"{f}={leaf[f]}" for f in differing
                                     if usual.get(f) != json.dumps(leaf[f]))])
                 for leaf in leaves]  # fmt: skip
        if len(set(named)) < len(named):  # not unique without the usual values: name them all
            named = [", ".join([label, *(f"{f}={leaf[f]}" for f in differing)]) for leaf in leaves]
        for i, text in zip(same, named, strict=True):
            labels[i] = text
    return labels


def _majority_values(leaves: list[dict[str, object]], fields: list[str]) -> dict[str, str]:
    """Field → the value (as JSON) that more than half of ``leaves`` hold, where one does: a
    one-factor sweep's base setting, which the labels then leave out (``D²CBRL-DQN,
    channel.delay=5`` rather than every channel field of every condition)."""
    found = {}
    for f in fields:
        value, count = Counter(json.dumps(leaf[f]) for leaf in leaves).most_common(1)[0]
        if 2 * count > len(leaves):
            found[f] = value
    return found


def _value_order(uid: str) -> tuple[tuple[int, Any], ...]:
    """Order of conditions that share a key: field by field (in name order), numbers by value
    and unset (``null``: no cap, no limit) after every number — ``max_cases`` 20, 50, 100,
    unlimited; ``delay`` 0, 5, 20 — not as the text of their JSON (100, 20, 50, null)."""
    order: list[tuple[int, Any]] = []
    for _, value in sorted(flatten(json.loads(uid)).items()):
        if isinstance(value, bool | int | float):
            order.append((0, float(value)))
        elif value is None:
            order.append((1, 0.0))
        else:
            order.append((2, json.dumps(value, sort_keys=True)))
    return tuple(order)


def _group(runs: Iterable[Run]) -> tuple[Condition, ...]:
    by_uid: dict[str, list[Run]] = {}
    for run in runs:
        by_uid.setdefault(_condition_uid(run.config), []).append(run)
    uids = sorted(
        by_uid, key=lambda u: (ConditionKey.of(by_uid[u][0].config).sort_key(), _value_order(u), u)
    )
    keys = [ConditionKey.of(by_uid[u][0].config) for u in uids]
    labels = _labels(keys, uids)
    return tuple(
        Condition(
            uid=uid,
            key=key,
            label=label,
            runs=tuple(sorted(by_uid[uid], key=lambda r: (r.seed, r.run_id))),
        )
        for uid, key, label in zip(uids, keys, labels, strict=True)
    )


def _experiment(
    folder: Path,
    runs: list[Run],
    unfinished: list[Path],
    unreadable: list[tuple[Path, str]],
) -> ExperimentResults:
    """One experiment folder's runs, named by its ``sweep.json`` if any, else by the folder."""
    name, profile, listed = folder.name, None, set()
    if (folder / "sweep.json").is_file():
        try:
            sweep = read_json(folder / "sweep.json")
        except ValueError:
            sweep = None  # the name and profile are only labels: the runs still report
        if isinstance(sweep, dict):
            name = str(sweep.get("experiment") or name)
            profile = str(sweep["profile"]) if sweep.get("profile") else None
            runs_listed = sweep.get("runs")
            if isinstance(runs_listed, list):
                listed = {r["run_id"] for r in runs_listed if isinstance(r, dict) and "run_id" in r}
    present = {p.name for p in unfinished} | {p.name for p, _ in unreadable}
    present |= {run.path.name for run in runs}
    return ExperimentResults(
        name=name,
        path=folder,
        profile=profile,
        conditions=_group(runs),
        unfinished=tuple(p.name for p in unfinished),
        unreadable=tuple((p.name, why) for p, why in unreadable),
        not_started=len(listed - present),
    )


def _experiments(root: Path) -> list[ExperimentResults]:
    found = scan(root)
    folders = {p.parent for p in found.unfinished} | {p.parent for p, _ in found.unreadable}
    folders |= {run.path.parent for run in found.runs}
    return [
        _experiment(
            folder,
            [run for run in found.runs if run.path.parent == folder],
            [p for p in found.unfinished if p.parent == folder],
            [(p, why) for p, why in found.unreadable if p.parent == folder],
        )
        for folder in sorted(folders)
    ]


def load_experiment(path: str | Path) -> ExperimentResults:
    """Read one experiment folder: every run below it, as one experiment."""
    folder = Path(path)
    if not folder.is_dir():
        raise ValueError(f"experiment folder {folder} does not exist")
    found = scan(folder)
    return _experiment(folder, list(found.runs), list(found.unfinished), list(found.unreadable))


def load_results(results_dir: str | Path) -> list[ExperimentResults]:
    """Every experiment folder (one holding run folders) at any depth below ``results_dir``,
    sorted by name.

    Raises a ValueError when ``results_dir`` does not exist or holds no finished run at all.
    """
    root = Path(results_dir)
    experiments = _experiments(root)
    if not any(e.n_finished for e in experiments):
        unfinished = sum(len(e.unfinished) for e in experiments)
        unreadable = sum(len(e.unreadable) for e in experiments)
        raise ValueError(
            f"results folder {root} holds no finished run (no <experiment>/<run_id>/summary.json;"
            f" {unfinished} unfinished and {unreadable} unreadable run folders found)"
        )
    return sorted(experiments, key=lambda e: (e.name, str(e.path)))
