"""d2cbrl.results: a results folder as pandas tables, and bad files named and skipped."""

from __future__ import annotations

import gzip
import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from d2cbrl import results
from d2cbrl.episodes import EPISODE_COLUMNS, read_episodes
from d2cbrl.results import ResultsWarning
from report.synthetic_results import base_config, write_run


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """Two experiments, nested one level deeper than a sweep writes them, plus an unfinished run."""
    root = tmp_path / "results"
    for seed in (0, 1):
        for algo in ("idqn", "d2cbrl"):
            write_run(root / "a" / "exp1-coords", base_config(algo=algo, seed=seed))
    write_run(root / "exp2", base_config(algo="d2cbrl", seed=0, **{"cbr.delta_zero": 0.0}))
    write_run(root / "exp2", base_config(algo="d2cbrl", seed=0, **{"cbr.delta_zero": 0.3}))
    write_run(root / "exp2", base_config(algo="d2cbrl", seed=5), finished=False)
    return root


def test_load_is_one_tidy_row_per_run_episode_and_agent(folder: Path) -> None:
    table = results.load(folder)
    ids = ["experiment", "run_id", "algo", "seed", "cbr.delta_zero"]
    assert list(table.columns) == [*ids, *EPISODE_COLUMNS]  # only delta_zero varies
    assert len(table) == 6 * 20 * 2  # finished runs × episodes × agents (unfinished left out)
    assert sorted(table.experiment.unique()) == ["exp1-coords", "exp2"]
    assert not table.duplicated(["run_id", "episode", "agent"]).any()
    run = folder / "exp2" / base_config(algo="d2cbrl", seed=0, **{"cbr.delta_zero": 0.3}).run_id()
    mine = table[table.run_id == run.name].reset_index(drop=True)
    assert set(mine["cbr.delta_zero"]) == {0.3} and set(mine.seed) == {0}
    on_disk = read_episodes(run / "episodes.csv")
    pd.testing.assert_frame_equal(mine[list(on_disk.columns)], on_disk)
    # The 17-column files have no team count and no case collisions: NA, not 0.
    assert table.team_case_base_size.isna().all() and table.case_collisions.isna().all()
    assert str(table.case_collisions.dtype) == "Int64"


def test_load_reads_both_schemas_and_gz_files(tmp_path: Path) -> None:
    old = write_run(tmp_path / "x", base_config(algo="d2cbrl", seed=0))
    new = write_run(tmp_path / "x", base_config(algo="d2cbrl", seed=1), team=True)
    packed = new / "episodes.csv.gz"
    packed.write_bytes(gzip.compress((new / "episodes.csv").read_bytes()))
    (new / "episodes.csv").unlink()
    table = results.load(tmp_path)
    assert table[table.seed == 0].team_case_base_size.isna().all()
    team = table[table.seed == 1].team_case_base_size
    assert team.notna().all() and (team > 0).any()
    trust = table.trust_interference  # a real-valued added column: nullable floats
    assert str(trust.dtype) == "Float64" and trust[table.seed == 0].isna().all()
    assert trust[table.seed == 1].notna().all()
    assert list(table.columns)[:4] == list(results.ID_COLUMNS)  # nothing else varies
    assert old.name in set(table.run_id)


def test_summaries_is_one_row_per_finished_run(folder: Path) -> None:
    table = results.summaries(folder)
    assert len(table) == 6
    assert list(table.columns[:5]) == ["experiment", "run_id", "algo", "seed", "cbr.delta_zero"]
    for row in table.itertuples():
        path = next(folder.rglob(f"{row.run_id}/summary.json"))
        summary = json.loads(path.read_text())
        assert row.success_rate == summary["success_rate"]
        assert row.per_agent_average_reward == summary["per_agent_average_reward"]
    by_algo = table[table.experiment == "exp1-coords"].groupby("algo").success_rate.mean()
    assert set(by_algo.index) == {"idqn", "d2cbrl"}


def _damage(folder: Path) -> dict[str, Path]:
    """One run with each kind of bad file; returns the file damaged, by kind."""
    runs = sorted(p.parent for p in (folder / "a" / "exp1-coords").glob("*/summary.json"))
    truncated, corrupt, foreign = runs[0], runs[1], runs[2]
    episodes = truncated / "episodes.csv"
    episodes.write_bytes(episodes.read_bytes()[:-7])  # cut inside the last row
    (corrupt / "summary.json").write_text('{"average_reward": 1.0,')
    stored = json.loads((foreign / "config.json").read_text())
    stored["config"]["env"]["wind"] = 3  # a field this version does not know
    stored["versions"]["d2cbrl"] = "9.9.9"
    (foreign / "config.json").write_text(json.dumps(stored))
    return {
        "truncated": episodes,
        "corrupt": corrupt / "summary.json",
        "foreign": foreign / "config.json",
    }


def test_bad_files_are_named_skipped_and_the_rest_loads(folder: Path) -> None:
    damaged = _damage(folder)
    with pytest.warns(ResultsWarning) as caught:
        table = results.load(folder)
    messages = [str(w.message) for w in caught]
    assert len(messages) == 3
    for path, why in (
        (damaged["truncated"], "ends in a partial line"),
        (damaged["corrupt"], "is not valid JSON"),
        (damaged["foreign"], "unknown config field env.wind (written by d2cbrl 9.9.9?)"),
    ):
        (message,) = [m for m in messages if str(path) in m]
        assert why in message and message.startswith(f"skipped run {path.parent}")
    assert table.run_id.nunique() == 3  # 6 finished - 3 damaged
    with pytest.warns(ResultsWarning) as caught:
        assert len(results.summaries(folder)) == 4  # reads no episode table: 2 damaged
    assert len(caught) == 2


def test_a_missing_folder_is_a_value_error_and_an_empty_one_empty_tables(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="does not exist"):
        results.load(tmp_path / "nowhere")
    assert results.load(tmp_path).empty and results.summaries(tmp_path).empty


def test_scan_finds_run_folders_at_any_depth(folder: Path, tmp_path: Path) -> None:
    found = results.scan(folder)
    assert len(found.runs) == 6 and len(found.unfinished) == 1 and not found.unreadable
    assert {run.experiment for run in found.runs} == {"exp1-coords", "exp2"}
    copy = tmp_path / "deeper" / "still"
    shutil.copytree(folder, copy)
    assert len(results.scan(tmp_path / "deeper").runs) == 6
    run = found.runs[0]
    assert isinstance(run.table["return"], np.ndarray) and run.value("nothing") is None
