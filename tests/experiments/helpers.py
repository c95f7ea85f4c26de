"""Helpers shared by the experiment-layer tests."""

from __future__ import annotations

from pathlib import Path

RESULT_FILES = ("episodes.csv", "summary.json", "config.json")


def assert_same_results(a: Path, b: Path, experiment: str) -> None:
    """Both results folders hold byte-identical finished runs of ``experiment``."""
    runs_a = sorted(p.name for p in (a / experiment).iterdir() if p.is_dir())
    runs_b = sorted(p.name for p in (b / experiment).iterdir() if p.is_dir())
    assert runs_a == runs_b and runs_a
    for run_id in runs_a:
        for name in RESULT_FILES:
            left, right = a / experiment / run_id / name, b / experiment / run_id / name
            assert left.read_bytes() == right.read_bytes(), f"{run_id}/{name} differs"
