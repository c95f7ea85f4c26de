"""Committed results are what the committed code computes: rerunning a committed smoke-size
run from its ``config.json`` gives the same ``episodes.csv`` and ``summary.json``, byte for byte.

A change of numbers (a new kernel, a new rule) or a machine on which one seed gives other
numbers fails here; then rerun and recommit the results (docs/usage.md#the-report says how)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from d2cbrl import TrainConfig, train

ROOT = Path(__file__).resolve().parents[1]
SMOKE_RUNS = sorted(p.parent for p in (ROOT / "results" / "smoke").glob("*/*/summary.json"))


def test_smoke_results_are_committed() -> None:
    assert len(SMOKE_RUNS) >= 3, "results/smoke/ must hold the committed smoke runs"


@pytest.mark.parametrize("run_dir", SMOKE_RUNS, ids=[p.name for p in SMOKE_RUNS])
def test_rerunning_a_committed_run_gives_its_files_byte_for_byte(
    run_dir: Path, tmp_path: Path
) -> None:
    stored = json.loads((run_dir / "config.json").read_text())
    assert len(stored["git_commit"].removesuffix("+dirty")) == 40  # provenance is recorded
    config = TrainConfig.from_dict(stored["config"])
    assert config.run_id() == run_dir.name == stored["run_id"]
    result = train(config, out_dir=tmp_path, threads=1)
    assert result.run_dir is not None
    for name in ("episodes.csv", "summary.json"):
        assert (result.run_dir / name).read_bytes() == (run_dir / name).read_bytes(), name
