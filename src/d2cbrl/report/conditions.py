"""A results folder's runs (read by :func:`d2cbrl.results.scan`), grouped into conditions,
grouped into experiments.

The layout (docs/design.md#run-folder); run folders are found at any depth, and an experiment
is the folder that holds run folders, so ``<results>`` may also be one experiment folder itself
(e.g. the ``--out`` folder of several ``d2cbrl train`` runs)::

    <results>/<experiment>/sweep.json            optional: {"experiment", "profile", "runs"}
    <results>/<experiment>/<run_id>/config.json  {"run_id", "config", "versions"}
    <results>/<experiment>/<run_id>/episodes.csv one row per agent and episode (or .csv.gz)
    <results>/<experiment>/<run_id>/summary.json present only once the run finished

Runs are grouped from their own ``config.json``, never from ``sweep.json``, so a partially
finished or hand-made folder reports too. A *condition* is every setting of the config except
the seed: its runs are the seeds that the tables and figures aggregate over. A run folder
without ``summary.json`` is unfinished and skipped (and counted); a finished run whose files
cannot be read is skipped with the file and the reason.

Reading a folder measures every run once (:func:`~d2cbrl.report.measures.measure_run`): the
report's one tidy table, a row per (condition, seed, metric) with its value
(:meth:`ExperimentResults.long_table`, with a column per field the experiment's axes set).
Every table, figure and claim reads its numbers from it (:meth:`Condition.values`) and picks
conditions by their config fields (:meth:`Condition.value`, :func:`find`, :func:`matches`),
grouped by the fields the experiment declares (:mod:`d2cbrl.catalog`).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from d2cbrl.catalog import get_experiment
from d2cbrl.catalog.page import ALGO_LABELS, Match
from d2cbrl.config import ALGORITHMS, TrainConfig
from d2cbrl.io import read_json
from d2cbrl.report.measures import measure_run
from d2cbrl.results import RunFolder as Run
from d2cbrl.results import config_fields, flatten, scan

__all__ = [
    "ALGO_LABELS",
    "LATER_FIELDS",
    "Condition",
    "ExperimentResults",
    "Run",
    "algo_label",
    "config_value",
    "find",
    "load_experiment",
    "load_results",
    "matches",
    "paired",
    "paper_order",
]

# Run = d2cbrl.results.RunFolder: one finished run (config, summary.json, episode table).


def algo_label(algo: str, sharing: bool = True) -> str:
    """The paper's name of an algorithm; D²CBRL-DQN without its channel says so."""
    label = ALGO_LABELS.get(algo, algo)
    return label if sharing else f"{label} (no sharing)"


def config_value(config: TrainConfig, field: str) -> Any:
    """The value of a dotted config field (``"algo"``, ``"env.n_agents"``)."""
    value: Any = config
    for part in field.split("."):
        value = getattr(value, part)
    return value


def paper_order(config: TrainConfig) -> tuple[Any, ...]:
    """The report's order of conditions: the paper's (IDQN, DQN_Sh(CBR), D²CBRL-DQN, then the
    other learners), sharing before none, then by :data:`_LABEL_FIELDS`' values."""
    rank = ALGORITHMS.index(config.algo) if config.algo in ALGORITHMS else len(ALGORITHMS)
    return (rank, not config.sharing, *(config_value(config, f) for f in _LABEL_FIELDS))


# The fields a label names first (in this order, where they vary), and how.
_LABEL_FIELDS: dict[str, Callable[[Any], str]] = {
    "env.global_coords": lambda v: "coords" if v else "no coords",
    "env.pogema.targets": lambda v: "per-agent targets" if v == "per_agent" else "shared target",
    "env.n_agents": lambda v: f"N={v}",
    "env.grid_size": lambda v: f"G={v}",
    "cbr.delta_zero": lambda v: f"δ⁰={v:g}",
    "cbr.on_collision": str,  # keep (the paper's) or distrust
}


@dataclasses.dataclass(frozen=True)
class Condition:
    """All seeds of one setting: the runs whose configs differ only in ``seed``."""

    uid: str  # canonical JSON of the config without its seed: stable across folders
    label: str
    runs: tuple[Run, ...]  # sorted by seed
    # metric id → (seed, value) of each run with a value, in run order: the condition's rows
    # of the tidy table
    measured: Mapping[str, tuple[tuple[int, float], ...]]

    @property
    def seeds(self) -> tuple[int, ...]:
        """The seeds of the runs, ascending."""
        return tuple(run.seed for run in self.runs)

    @property
    def config(self) -> TrainConfig:
        """The shared config (that of the first seed)."""
        return self.runs[0].config

    @property
    def algo(self) -> str:
        """The learner (``config.algo``)."""
        return self.config.algo

    @property
    def sharing(self) -> bool:
        """Whether the learner shares (``config.sharing``)."""
        return self.config.sharing

    def value(self, field: str) -> Any:
        """The condition's value of a dotted config field (``"env.n_agents"``)."""
        return config_value(self.config, field)

    def values(self, metric: str) -> tuple[float, ...]:
        """``metric`` of each run that has a value, in seed order."""
        return tuple(value for _, value in self.measured.get(metric, ()))

    def seeds_with(self, metric: str) -> tuple[int, ...]:
        """The seeds of the runs with a value of ``metric``, in seed order."""
        return tuple(seed for seed, _ in self.measured.get(metric, ()))

    def per_seed(self, metric: str) -> dict[int, float]:
        """Seed → ``metric`` of that seed's run, for the runs that have a value."""
        return dict(self.measured.get(metric, ()))


def paired(
    baseline: Condition | None, ours: Condition | None, metric: str
) -> tuple[list[int], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The seeds both conditions have a value of ``metric`` for, ascending, and those values:
    (seeds, the baseline's, ours) — paired, since a seed's runs meet the same layouts. A
    missing condition pairs no seed."""
    x_seeds = {} if baseline is None else baseline.per_seed(metric)
    y_seeds = {} if ours is None else ours.per_seed(metric)
    seeds = sorted(set(x_seeds) & set(y_seeds))
    return (
        seeds,
        np.array([x_seeds[s] for s in seeds], dtype=np.float64),
        np.array([y_seeds[s] for s in seeds], dtype=np.float64),
    )


def matches(condition: Condition, match: Match) -> bool:
    """Whether ``condition`` holds every value of ``match`` (floats within :func:`math.isclose`)."""
    return all(
        math.isclose(condition.value(f), v) if isinstance(v, float) else condition.value(f) == v
        for f, v in match.items()
    )


def find(conditions: Sequence[Condition], match: Match | None) -> Condition | None:
    """The one condition that matches ``match``; None when none or several do (or no match)."""
    if match is None:
        return None
    found = [c for c in conditions if matches(c, match)]
    return found[0] if len(found) == 1 else None


@dataclasses.dataclass(frozen=True)
class ExperimentResults:
    """One experiment folder: its finished runs grouped into conditions, and what was skipped."""

    name: str  # the experiment id ("exp1-coords", …): sweep.json's, else the folder's name
    path: Path
    profile: str | None  # from sweep.json, when there is one
    conditions: tuple[Condition, ...]  # in the paper's order (paper_order)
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

    @property
    def axes(self) -> tuple[str, ...]:
        """The dotted config fields the experiment varies: those its declaration's axes set
        (:mod:`d2cbrl.catalog`), else those in which its conditions differ."""
        try:
            return get_experiment(self.name).fields
        except ValueError:
            return tuple(config_fields([c.config for c in self.conditions]))

    def long_table(self) -> pd.DataFrame:
        """The tidy table: one row per (condition, seed, metric) with a value — columns
        ``condition`` (its label), a column per field of :attr:`axes`, ``seed``, ``metric``,
        ``value``; conditions in the report's order, then metrics in
        :data:`~d2cbrl.report.measures.METRICS` order, then seeds."""
        axes = self.axes
        rows = [
            (c.label, *(c.value(f) for f in axes), seed, metric, value)
            for c in self.conditions
            for metric, values in c.measured.items()
            for seed, value in values
        ]
        return pd.DataFrame(rows, columns=["condition", *axes, "seed", "metric", "value"])


#: Config fields (or sections) that joined the config after the committed reports were built:
#: at their default they stay out of a condition's uid, so that every earlier condition keeps
#: its uid and so its bootstrap. A field added to the config joins this list.
LATER_FIELDS: tuple[str, ...] = (
    "native_kernels",
    "env.kind",
    "env.pogema",
    "dqn.train_frequency",
    "cbr.on_collision",
)
_DEFAULTS = TrainConfig().to_dict()


def _condition_uid(config: TrainConfig) -> str:
    data = config.to_dict()
    del data["seed"]
    for dotted in LATER_FIELDS:
        *path, name = dotted.split(".")
        section, default = data, _DEFAULTS
        for part in path:
            section, default = section[part], default[part]
        if section[name] == default[name]:
            del section[name]
    return json.dumps(data, sort_keys=True, separators=(",", ":"))


def _labels(configs: list[TrainConfig], uids: list[str]) -> list[str]:
    """Algorithm name, plus the :data:`_LABEL_FIELDS` that vary across the experiment, plus
    (only where two conditions would still read the same) the other config fields in which
    they differ."""
    varying = [f for f in _LABEL_FIELDS if len({config_value(c, f) for c in configs}) > 1]
    labels = []
    for config in configs:
        parts = [algo_label(config.algo, config.sharing)]
        parts += [_LABEL_FIELDS[f](config_value(config, f)) for f in varying]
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


def _measured(runs: Sequence[Run]) -> dict[str, tuple[tuple[int, float], ...]]:
    """The tidy rows of one condition: metric → (seed, value) per run with a value."""
    rows: dict[str, list[tuple[int, float]]] = {}
    for run in runs:
        for metric, value in measure_run(run).items():
            rows.setdefault(metric, []).append((run.seed, value))
    return {metric: tuple(values) for metric, values in rows.items()}


def _group(runs: Iterable[Run]) -> tuple[Condition, ...]:
    by_uid: dict[str, list[Run]] = {}
    for run in runs:
        by_uid.setdefault(_condition_uid(run.config), []).append(run)
    uids = sorted(by_uid, key=lambda u: (paper_order(by_uid[u][0].config), _value_order(u), u))
    labels = _labels([by_uid[u][0].config for u in uids], uids)
    conditions = []
    for uid, label in zip(uids, labels, strict=True):
        ordered = tuple(sorted(by_uid[uid], key=lambda r: (r.seed, r.run_id)))
        conditions.append(
            Condition(uid=uid, label=label, runs=ordered, measured=_measured(ordered))
        )
    return tuple(conditions)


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
