"""The experiment layer: resumable sweeps over the experiments of :mod:`d2cbrl.catalog`.

>>> from d2cbrl.experiments import LocalExecutor, experiment_runs, run_sweep
>>> runs = experiment_runs("exp1-coords", profile="quick")              # doctest: +SKIP
>>> result = run_sweep(runs, "results", executor=LocalExecutor(2))      # doctest: +SKIP

The experiments themselves — grids, profiles, report pages — are declared in
:mod:`d2cbrl.catalog` (re-exported here). Modules: :mod:`~d2cbrl.experiments.sweep`
(``run_sweep``), :mod:`~d2cbrl.experiments.outcomes` (what it returns),
:mod:`~d2cbrl.experiments.progress`, :mod:`~d2cbrl.experiments.executors` (serial, local
processes, Ray) and the CLI in :mod:`~d2cbrl.experiments.command`. Names are loaded lazily, so
registering ``d2cbrl sweep`` with the CLI does not import torch.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__all__ = [
    "ALL_EXPERIMENTS",
    "PAPER_EXPERIMENTS",
    "PROFILES",
    "Experiment",
    "LocalExecutor",
    "RayExecutor",
    "RunSpec",
    "SerialExecutor",
    "SweepResult",
    "experiment_configs",
    "experiment_runs",
    "run_sweep",
]

if TYPE_CHECKING:
    from d2cbrl.catalog import (
        ALL_EXPERIMENTS,
        PAPER_EXPERIMENTS,
        PROFILES,
        Experiment,
        RunSpec,
        experiment_configs,
        experiment_runs,
    )
    from d2cbrl.experiments.executors import LocalExecutor, RayExecutor, SerialExecutor
    from d2cbrl.experiments.sweep import SweepResult, run_sweep

_LAZY = {
    "ALL_EXPERIMENTS": "catalog",
    "PAPER_EXPERIMENTS": "catalog",
    "PROFILES": "catalog",
    "Experiment": "catalog",
    "RunSpec": "catalog",
    "experiment_configs": "catalog",
    "experiment_runs": "catalog",
    "LocalExecutor": "executors",
    "RayExecutor": "executors",
    "SerialExecutor": "executors",
    "SweepResult": "sweep",
    "run_sweep": "sweep",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        where = _LAZY[name]
        module = importlib.import_module(
            "d2cbrl.catalog" if where == "catalog" else f"d2cbrl.experiments.{where}"
        )
        return getattr(module, name)
    raise AttributeError(f"module 'd2cbrl.experiments' has no attribute {name!r}")
