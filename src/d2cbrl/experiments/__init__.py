"""The experiment layer: the paper's experiments as data, and resumable sweeps over them.

>>> from d2cbrl.experiments import LocalExecutor, experiment_runs, run_sweep
>>> runs = experiment_runs("exp1-coords", profile="quick")              # doctest: +SKIP
>>> result = run_sweep(runs, "results", executor=LocalExecutor(2))      # doctest: +SKIP

Modules: :mod:`~d2cbrl.experiments.grids` (the experiments, profiles and their runs),
:mod:`~d2cbrl.experiments.sweep` (``run_sweep``), :mod:`~d2cbrl.experiments.executors`
(serial, local processes, Ray) and the CLI in :mod:`~d2cbrl.experiments.command`. Names are
loaded lazily, so registering ``d2cbrl sweep`` with the CLI does not import torch.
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
    from d2cbrl.experiments.executors import LocalExecutor, RayExecutor, SerialExecutor
    from d2cbrl.experiments.grids import (
        ALL_EXPERIMENTS,
        PAPER_EXPERIMENTS,
        PROFILES,
        Experiment,
        RunSpec,
        experiment_configs,
        experiment_runs,
    )
    from d2cbrl.experiments.sweep import SweepResult, run_sweep

_LAZY = {
    "ALL_EXPERIMENTS": "grids",
    "PAPER_EXPERIMENTS": "grids",
    "PROFILES": "grids",
    "Experiment": "grids",
    "RunSpec": "grids",
    "experiment_configs": "grids",
    "experiment_runs": "grids",
    "LocalExecutor": "executors",
    "RayExecutor": "executors",
    "SerialExecutor": "executors",
    "SweepResult": "sweep",
    "run_sweep": "sweep",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module = importlib.import_module(f"d2cbrl.experiments.{_LAZY[name]}")
        return getattr(module, name)
    raise AttributeError(f"module 'd2cbrl.experiments' has no attribute {name!r}")
