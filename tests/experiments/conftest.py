"""Fixtures of the experiment-layer tests: uninterrupted reference sweeps, run once."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from d2cbrl.catalog import experiment_runs
from d2cbrl.experiments.executors import SerialExecutor
from d2cbrl.experiments.sweep import run_sweep


@pytest.fixture(scope="session")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], Path]:
    """``reference(name)``: the folder of an uninterrupted serial smoke sweep of ``name``."""
    done: dict[str, Path] = {}

    def get(name: str) -> Path:
        if name not in done:
            out = tmp_path_factory.mktemp(f"reference-{name}")
            result = run_sweep(
                experiment_runs(name, "smoke"), out, executor=SerialExecutor(), progress=False
            )
            assert result.ok
            done[name] = out
        return done[name]

    return get
