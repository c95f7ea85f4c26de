"""Helpers shared by the experiment-layer tests."""

from __future__ import annotations

import json
from pathlib import Path

RESULT_FILES = ("episodes.csv", "summary.json", "config.json")


def assert_same_results(a: Path, b: Path, experiment: str) -> None:
    """Both results folders hold byte-identical finished runs of ``experiment`` (config.json:
    equal but for the ``segments`` of runs trained in pieces)."""
    runs_a = sorted(p.name for p in (a / experiment).iterdir() if p.is_dir())
    runs_b = sorted(p.name for p in (b / experiment).iterdir() if p.is_dir())
    assert runs_a == runs_b and runs_a
    for run_id in runs_a:
        for name in RESULT_FILES:
            left, right = a / experiment / run_id / name, b / experiment / run_id / name
            if name == "config.json":  # the same but for the segments a resume adds
                assert _unsegmented(left) == _unsegmented(right), f"{run_id}/{name} differs"
            else:
                assert left.read_bytes() == right.read_bytes(), f"{run_id}/{name} differs"


def _unsegmented(path: Path) -> dict:
    stored = json.loads(path.read_text())
    assert stored["segments"][-1]["git_commit"] == stored["git_commit"]
    del stored["segments"]
    return stored
