"""Committed results are what the committed code computes: rerunning a committed smoke-size
run from its ``config.json`` gives the same ``episodes.csv`` and ``summary.json``, byte for byte
— on the columns the committed file has (a file written before a column was added lacks it;
the rerun's rows, written in the committed file's columns, must be its bytes).

A change of numbers (a new kernel, a new rule) or a machine on which one seed gives other
numbers fails here; then rerun and recommit the results (docs/usage.md#the-report says how)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from d2cbrl import TrainConfig, train
from d2cbrl.episodes import project_rows, read_episodes, write_episodes_csv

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
    assert (result.run_dir / "summary.json").read_bytes() == (run_dir / "summary.json").read_bytes()
    rerun = _in_columns_of(run_dir / "episodes.csv", result.episodes, tmp_path)
    assert rerun.read_bytes() == (run_dir / "episodes.csv").read_bytes()


def _in_columns_of(committed: Path, rows: list, tmp_path: Path) -> Path:
    """``rows`` written as ``episodes.csv`` in the columns of the ``committed`` file."""
    path = tmp_path / "in_committed_columns.csv"
    write_episodes_csv(project_rows(rows, tuple(read_episodes(committed).columns)), path)
    return path


# A quick run whose kernels matter: runs made with other kernels (AVX-512 against AVX2, or
# SSE) part from these bytes at episodes 36 and 42; smoke runs are too short to ever part.
DRIFT_RUN = ROOT / "results" / "quick" / "exp1-nocoords" / "d5282bebe1a3"  # D²CBRL-DQN, seed 0
DRIFT_EPISODES = 50


def test_a_committed_quick_run_reruns_byte_for_byte_past_where_other_kernels_part(
    tmp_path: Path,
) -> None:
    """The drift check, on whatever CPU runs the tests: the first 50 episodes of a committed
    quick run, rerun with the pinned kernels, give its episode rows byte for byte. It fails on
    a CPU (or torch build) whose pinned kernels still round differently, naming the first
    episode that differs and both machines."""
    from d2cbrl.runs import machine

    stored = json.loads((DRIFT_RUN / "config.json").read_text())
    assert stored["kernels"]["native"] is False  # made with the pinned kernels
    config = TrainConfig.from_dict(stored["config"]).replace(episodes=DRIFT_EPISODES)
    result = train(config, out_dir=tmp_path, threads=1)
    assert result.run_dir is not None
    n_agents = config.env.n_agents
    committed = (DRIFT_RUN / "episodes.csv").read_text().splitlines()
    rerun = _in_columns_of(DRIFT_RUN / "episodes.csv", result.episodes, tmp_path)
    rerun = rerun.read_text().splitlines()
    assert len(rerun) == 1 + DRIFT_EPISODES * n_agents and rerun[0] == committed[0]
    differing = [i for i, (a, b) in enumerate(zip(rerun, committed, strict=False)) if a != b]
    assert not differing, (
        f"episode {(differing[0] - 1) // n_agents} differs from the committed run made on "
        f"{stored['machine']} with {stored['kernels']}; this machine: {machine()}"
    )


def test_every_copy_of_a_run_id_holds_the_same_rows() -> None:
    """One run id, one content: where a run is committed in several experiments' folders
    (a study reuses Experiment 1's runs), the copies agree on every column both have (a file
    written before a column existed lacks it), so results.load sees one run, not two."""
    from d2cbrl.episodes import episodes_file, read_episodes

    folders: dict[str, list[Path]] = {}
    for config in sorted((ROOT / "results").glob("**/config.json")):
        folders.setdefault(config.parent.name, []).append(config.parent)
    copies = {run_id: dirs for run_id, dirs in folders.items() if len(dirs) > 1}
    assert copies, "results/ holds no run in two folders: this test checks nothing"
    for run_id, dirs in copies.items():
        first = read_episodes(episodes_file(dirs[0]))
        for other_dir in dirs[1:]:
            other = read_episodes(episodes_file(other_dir))
            common = [c for c in first.columns if c in other.columns]
            assert first[common].equals(other[common]), (
                f"{run_id}: {other_dir.relative_to(ROOT)} differs from {dirs[0].relative_to(ROOT)}"
            )
