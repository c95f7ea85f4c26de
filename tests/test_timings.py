"""Training times: the sweep's ``timings.csv`` and the report's timing table."""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any

import pytest

import d2cbrl.experiments.sweep as sweep
import d2cbrl.provenance as provenance
import d2cbrl.timings as timings
import d2cbrl.training as training
from d2cbrl.catalog import experiment_runs
from d2cbrl.experiments.executors import SerialExecutor
from d2cbrl.experiments.sweep import run_sweep
from d2cbrl.report.conditions import load_results
from d2cbrl.report.timing import timing_table
from d2cbrl.timings import TIMING_COLUMNS, TIMINGS_FILE, append_timing, read_timings

SMOKE = "exp1-coords"  # 3 runs of 6 episodes


class _Killed(BaseException):
    """Stands for a SIGKILL: nothing may catch it."""


def _row(**changes: Any) -> dict[str, Any]:
    row: dict[str, Any] = {
        "run_id": "abc",
        "algo": "idqn",
        "seed": 0,
        "first_episode": 0,
        "episodes": 6,
        "wall_s": 3600.0,
        "cpu_s": 1800.0,
        "workers": 2,
        "machine": "CPU X",
        "finished_at": "2026-12-17T00:00:00Z",
        "git_commit": "deadbeef",
    }
    return {**row, **changes}


def _sweep(out: Path, **kwargs: Any) -> Any:
    return run_sweep(
        experiment_runs(SMOKE, "smoke"), out, executor=SerialExecutor(), progress=False, **kwargs
    )


def test_rows_round_trip_and_a_file_that_is_not_ours_is_refused_untouched(tmp_path: Path) -> None:
    append_timing(tmp_path, _row())
    append_timing(tmp_path, _row(run_id="def", wall_s=1.5, workers=None))
    frame = read_timings(tmp_path)
    assert tuple(frame.columns) == TIMING_COLUMNS
    assert frame["run_id"].tolist() == ["abc", "def"]
    assert frame["wall_s"].tolist() == [3600.0, 1.5]
    assert frame["workers"].isna().tolist() == [False, True]

    with pytest.raises(ValueError, match="missing \\['git_commit'\\]"):
        append_timing(tmp_path, {k: v for k, v in _row().items() if k != "git_commit"})
    path = tmp_path / TIMINGS_FILE
    path.write_text("run_id,wall\nabc,1\n")
    with pytest.raises(ValueError, match=f"{TIMINGS_FILE} is not a timings file"):
        append_timing(tmp_path, _row())
    assert path.read_text() == "run_id,wall\nabc,1\n"
    path.write_text(",".join(TIMING_COLUMNS) + "\nabc,idqn,0,0,6,fast,1,2,m,t,c\n")
    with pytest.raises(ValueError, match="column wall_s holds a value that is not a number"):
        read_timings(tmp_path)


def test_a_sweep_times_each_run_it_trains_once_and_from_its_resume(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    runs = experiment_runs(SMOKE, "smoke")
    real = training.Episode

    def killed_at_5(env: Any, learner: Any, episode: int, **kwargs: Any) -> Any:
        if learner.config.algo == "dqn_sh_cbr" and episode == 5:
            raise _Killed()
        return real(env, learner, episode, **kwargs)

    monkeypatch.setattr(training, "Episode", killed_at_5)
    with pytest.raises(_Killed):
        _sweep(tmp_path, checkpoint_every=2)
    frame = read_timings(tmp_path / SMOKE)
    assert frame["run_id"].tolist() == [runs[0].run_id]  # idqn finished; the killed run has none
    monkeypatch.undo()

    _sweep(tmp_path, checkpoint_every=2)
    _sweep(tmp_path)  # everything finished: skipped, no new row
    frame = read_timings(tmp_path / SMOKE)
    assert frame["run_id"].tolist() == [r.run_id for r in runs]
    assert frame["algo"].tolist() == ["idqn", "dqn_sh_cbr", "d2cbrl"]
    assert frame["first_episode"].tolist() == [0, 4, 0]  # dqn_sh_cbr resumed at its checkpoint
    assert frame["episodes"].tolist() == [6, 6, 6]
    assert (frame["wall_s"] > 0).all() and (frame["cpu_s"] > 0).all()
    assert frame["workers"].tolist() == [1, 1, 1]
    assert frame["machine"].str.len().gt(0).all()


def test_the_timing_table_sums_the_finished_runs_last_rows(tmp_path: Path) -> None:
    _sweep(tmp_path)
    runs = experiment_runs(SMOKE, "smoke")
    (tmp_path / SMOKE / TIMINGS_FILE).unlink()
    append_timing(tmp_path / SMOKE, _row(run_id=runs[0].run_id, wall_s=9999.0))  # superseded
    append_timing(tmp_path / SMOKE, _row(run_id=runs[0].run_id, wall_s=3600.0, cpu_s=3240.0))
    append_timing(
        tmp_path / SMOKE,
        _row(run_id=runs[1].run_id, first_episode=4, wall_s=1800.0, cpu_s=1620.0, machine="B"),
    )
    append_timing(tmp_path / SMOKE, _row(run_id="not-a-finished-run", wall_s=7200.0))
    table = timing_table(load_results(tmp_path))
    assert table.rows == (
        (f"`{SMOKE}`", "3", "2", "8 of 18", "1.50", "1.35", "0.90", "2", "B, CPU X"),
    )
    assert table.data[0][:7] == (SMOKE, 3, 2, 8, 18, 5400.0, 4860.0)


def test_an_unreadable_timings_file_is_named_and_the_experiment_counted_untimed(
    tmp_path: Path,
) -> None:
    _sweep(tmp_path)
    (tmp_path / SMOKE / TIMINGS_FILE).write_text("nonsense\n1\n")
    table = timing_table(load_results(tmp_path))
    assert table.rows[0][2:6] == ("0", "0 of 18", "—", "—")
    assert any("is not a timings file" in note for note in table.notes)


def test_a_timings_file_that_cannot_be_written_warns_and_the_sweep_goes_on(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / SMOKE).mkdir()
    (tmp_path / SMOKE / TIMINGS_FILE).write_text("not,ours\n")
    result = _sweep(tmp_path)
    assert result.ok and all((o.run_dir / "summary.json").exists() for o in result.outcomes)
    assert capsys.readouterr().err.count("its time not recorded") == 3
    assert (tmp_path / SMOKE / TIMINGS_FILE).read_text() == "not,ours\n"


def test_the_machine_and_commit_of_a_row_are_the_workers_not_the_drivers(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On Ray the worker is another machine, and a checkout can move on while a sweep runs: a
    row names what the worker reported, whatever the driver's own machine and HEAD are."""
    monkeypatch.setattr(timings, "machine_name", lambda: "Driver CPU")
    monkeypatch.setattr(sweep, "source_commit", lambda: "driver-commit")
    run = experiment_runs(SMOKE, "smoke")[0]
    worker = sweep._TaskResult({}, None, 12.3, 4.56, 0, "Worker CPU", "worker-commit")
    sweep._record_timing(run, tmp_path, worker, workers=2)
    frame = read_timings(tmp_path / SMOKE)
    assert frame[["machine", "git_commit", "wall_s", "cpu_s", "workers"]].values.tolist() == [
        ["Worker CPU", "worker-commit", 12.3, 4.6, 2]
    ]


def test_the_source_commit_is_read_once_per_process(monkeypatch: pytest.MonkeyPatch) -> None:
    """A commit made while a sweep runs must not be recorded as the code its workers import."""
    calls: list[tuple[str, ...]] = []

    def git(args: list[str], **kwargs: Any) -> subprocess.CompletedProcess[str]:
        calls.append(tuple(args))
        head = "a" * 40 if len(calls) <= 2 else "b" * 40  # HEAD moves after the first read
        return subprocess.CompletedProcess(args, 0, head if "rev-parse" in args else "", "")

    monkeypatch.setattr(provenance.subprocess, "run", git)
    provenance.source_commit.cache_clear()
    try:
        assert provenance.source_commit() == "a" * 40
        assert provenance.source_commit() == "a" * 40
        assert len(calls) == 2  # rev-parse and status, once
    finally:
        provenance.source_commit.cache_clear()


def test_the_machine_names_the_first_processors_model_family_and_number(tmp_path: Path) -> None:
    """Two generations of one model name tell apart by their family and model numbers; only
    the first processor's block counts."""
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text(
        "processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 23\nmodel\t\t: 1\n"
        "model name\t: AMD EPYC\nstepping\t: 2\n\n"
        "processor\t: 1\ncpu family\t: 25\nmodel\t\t: 17\nmodel name\t: AMD EPYC 9B14\n"
    )
    assert timings.machine_name(cpuinfo) == "AMD EPYC (family 23, model 1)"
    cpuinfo.write_text("processor\t: 0\nmodel name\t: Some CPU\nmodel\t\t: 85\n")
    assert timings.machine_name(cpuinfo) == "Some CPU"  # no family: the bare name
    assert timings.machine_name(tmp_path / "absent")  # no file: platform's name, never empty
