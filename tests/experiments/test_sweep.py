"""run_sweep: run folders, sweep.json, skipping, failures, interrupt-and-resume."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import pytest

import d2cbrl.io
import d2cbrl.training as training
from d2cbrl.catalog import experiment_runs
from d2cbrl.config import TrainConfig
from d2cbrl.experiments.executors import Done, SerialExecutor
from d2cbrl.experiments.sweep import run_sweep
from experiments.helpers import assert_same_results

SMOKE = "exp1-coords"  # 3 runs (idqn, dqn_sh_cbr, d2cbrl) of 6 episodes


class _Killed(BaseException):
    """Stands for a SIGKILL / Ctrl-C: not an Exception, so nothing may catch it."""


def _sweep(out: Path, **kwargs: Any) -> Any:
    kwargs.setdefault("executor", SerialExecutor())
    return run_sweep(experiment_runs(SMOKE, "smoke"), out, progress=False, **kwargs)


def _patch_run_episode(
    monkeypatch: pytest.MonkeyPatch, algo: str, episode: int, error: BaseException
) -> None:
    """Make ``algo``'s runs raise ``error`` when they reach ``episode``."""
    real = training.Episode

    def run_episode(env: Any, learner: Any, ep: int, **kwargs: Any) -> Any:
        if learner.config.algo == algo and ep == episode:
            raise error
        return real(env, learner, ep, **kwargs)

    monkeypatch.setattr(training, "Episode", run_episode)


def test_sweep_writes_run_folders_and_sweep_json(tmp_path: Path, reference: Callable) -> None:
    result = _sweep(tmp_path)
    runs = experiment_runs(SMOKE, "smoke")
    assert result.ok and [o.status for o in result.outcomes] == ["finished"] * 3
    assert [o.run for o in result.outcomes] == runs  # in the order given
    for outcome, run in zip(result.outcomes, runs, strict=True):
        run_dir = tmp_path / SMOKE / run.run_id
        assert outcome.run_dir == run_dir
        assert {p.name for p in run_dir.iterdir()} >= {
            "config.json",
            "episodes.csv",
            "summary.json",
        }
        assert outcome.summary == json.loads((run_dir / "summary.json").read_text())
    sweep = json.loads((tmp_path / SMOKE / "sweep.json").read_text())
    assert sweep["experiment"] == SMOKE and sweep["profile"] == "smoke"
    assert sweep["artefacts"] == ["table1", "fig3a", "fig3b"] and sweep["axes"] == ["algo"]
    assert [e["run_id"] for e in sweep["runs"]] == [r.run_id for r in runs]
    assert [e["label"] for e in sweep["runs"]] == [r.label for r in runs]
    assert [TrainConfig.from_dict(e["config"]) for e in sweep["runs"]] == [r.config for r in runs]
    assert_same_results(tmp_path, reference(SMOKE), SMOKE)  # a sweep is a pure function too
    groups = result.groups()
    assert [g.label for g in groups] == [{"algo": a} for a in ("idqn", "dqn_sh_cbr", "d2cbrl")]


def test_a_second_sweep_skips_finished_runs_without_training(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    first = _sweep(tmp_path)
    files = sorted(p for p in (tmp_path / SMOKE).rglob("*") if p.parent.name != SMOKE)
    stamps = [p.stat().st_mtime_ns for p in files]

    def no_training(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("a finished run was trained again")

    monkeypatch.setattr(training, "train", no_training)

    class NoWorkers(SerialExecutor):
        def map_unordered(self, fn: Callable, items: Sequence) -> Iterator[Done]:
            assert not list(items), "a worker was started for a finished run"
            return iter(())

    second = _sweep(tmp_path, executor=NoWorkers())
    assert [o.status for o in second.outcomes] == ["skipped"] * 3 and second.ok
    assert [o.summary for o in second.outcomes] == [o.summary for o in first.outcomes]
    assert [p.stat().st_mtime_ns for p in files] == stamps


def test_a_failing_run_is_recorded_and_the_others_finish(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, reference: Callable
) -> None:
    _patch_run_episode(monkeypatch, "dqn_sh_cbr", 3, ValueError("boom at episode 3"))
    result = _sweep(tmp_path, checkpoint_every=2)
    assert [o.status for o in result.outcomes] == ["finished", "failed", "finished"]
    assert not result.ok and [o.run.label for o in result.failed] == [{"algo": "dqn_sh_cbr"}]
    failed = result.failed[0]
    assert failed.error == "ValueError: boom at episode 3" and failed.summary is None
    error_text = (failed.run_dir / "error.txt").read_text()
    assert error_text.startswith("ValueError: boom at episode 3\n")
    assert "Traceback (most recent call last)" in error_text and "run_episode" in error_text
    assert not (failed.run_dir / "summary.json").exists()
    assert (failed.run_dir / "checkpoint.pt").exists()

    monkeypatch.undo()  # the cause is fixed: the same sweep again
    again = _sweep(tmp_path, checkpoint_every=2)
    assert [o.status for o in again.outcomes] == ["skipped", "finished", "skipped"]
    assert not (failed.run_dir / "error.txt").exists()  # removed once the run succeeded
    assert_same_results(tmp_path, reference(SMOKE), SMOKE)


def test_an_interrupted_sweep_resumes_from_checkpoints_byte_identical(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, reference: Callable
) -> None:
    runs = experiment_runs(SMOKE, "smoke")
    _patch_run_episode(monkeypatch, "dqn_sh_cbr", 5, _Killed())
    with pytest.raises(_Killed):
        _sweep(tmp_path, checkpoint_every=2)
    idqn, shared, distributed = (tmp_path / SMOKE / r.run_id for r in runs)
    assert (idqn / "summary.json").exists()
    assert (shared / "checkpoint.pt").exists() and not (shared / "summary.json").exists()
    assert not distributed.exists()  # never started
    assert (tmp_path / SMOKE / "sweep.json").exists()

    monkeypatch.undo()
    episodes_run: list[tuple[str, int]] = []
    real = training.Episode

    def recording(env: Any, learner: Any, episode: int, **kwargs: Any) -> Any:
        episodes_run.append((learner.config.algo, episode))
        return real(env, learner, episode, **kwargs)

    monkeypatch.setattr(training, "Episode", recording)
    result = _sweep(tmp_path, checkpoint_every=2)
    assert [o.status for o in result.outcomes] == ["skipped", "finished", "finished"]
    # dqn_sh_cbr continued from its checkpoint at episode 4; idqn was not run again.
    assert [e for a, e in episodes_run if a == "dqn_sh_cbr"] == [4, 5]
    assert not [e for a, e in episodes_run if a == "idqn"]
    assert not (shared / "checkpoint.pt").exists()
    assert_same_results(tmp_path, reference(SMOKE), SMOKE)


def test_sweep_json_accumulates_seeds_and_refuses_another_profile(tmp_path: Path) -> None:
    run_sweep(
        experiment_runs(SMOKE, "smoke", seeds=[0]),
        tmp_path,
        executor=SerialExecutor(),
        progress=False,
    )
    fake = _NoRun()
    run_sweep(experiment_runs(SMOKE, "smoke", seeds=[1]), tmp_path, executor=fake, progress=False)
    listed = json.loads((tmp_path / SMOKE / "sweep.json").read_text())["runs"]
    assert [e["seed"] for e in listed] == [0, 0, 0, 1, 1, 1]
    before = (tmp_path / SMOKE / "sweep.json").read_bytes()
    with pytest.raises(ValueError, match=r"'smoke' profile .* another output folder"):
        run_sweep(experiment_runs(SMOKE, "quick"), tmp_path, executor=fake, progress=False)
    assert (tmp_path / SMOKE / "sweep.json").read_bytes() == before
    assert fake.calls == 1  # the refused sweep ran nothing


class _NoRun:
    """An executor that runs nothing: every item fails as if its worker had died."""

    def __init__(self) -> None:
        self.calls = 0
        self.items: list[Any] = []

    def map_unordered(self, fn: Callable, items: Sequence) -> Iterator[Done]:
        self.calls += 1
        self.items = list(items)
        for item in self.items:
            yield Done(item, None, RuntimeError("worker died"))


def test_a_dead_worker_is_recorded_as_a_failure(tmp_path: Path) -> None:
    result = run_sweep(experiment_runs(SMOKE, "smoke"), tmp_path, executor=_NoRun(), progress=False)
    assert [o.status for o in result.outcomes] == ["failed"] * 3
    for outcome in result.outcomes:
        assert outcome.error == "RuntimeError: worker died"
        assert (outcome.run_dir / "error.txt").read_text().startswith("RuntimeError: worker died")


def test_each_seed_starts_its_longest_runs_first(tmp_path: Path) -> None:
    fake = _NoRun()
    runs = experiment_runs("exp3", "smoke", seeds=[1, 0])
    run_sweep(runs, tmp_path, executor=fake, progress=False)
    started = [runs[task.position] for task in fake.items]
    keys = [(-r.seed, -r.config.env.n_agents) for r in started]
    assert keys == sorted(keys)  # seed 1 (given first), then seed 0; within: N = 8, 6, 4, 2
    assert sorted(r.run_id for r in started) == sorted(r.run_id for r in runs)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"runs": "twice"}, "same run"),
        ({"runs": ["not a run"]}, r"runs\[0\] must be a RunSpec"),
        ({"checkpoint_every": 0}, "checkpoint_every"),
        ({"checkpoint_every": 2.5}, "checkpoint_every"),
        ({"executor": object()}, "map_unordered"),
    ],
)
def test_bad_arguments_are_value_errors_before_any_write(
    tmp_path: Path, change: dict, message: str
) -> None:
    runs: Any = experiment_runs(SMOKE, "smoke")
    kwargs: dict[str, Any] = {"executor": _NoRun(), "progress": False}
    kwargs.update({k: v for k, v in change.items() if k != "runs"})
    if change.get("runs") == "twice":
        runs = runs + runs[:1]
    elif "runs" in change:
        runs = change["runs"]
    with pytest.raises(ValueError, match=message):
        run_sweep(runs, tmp_path / "out", **kwargs)
    assert not (tmp_path / "out").exists()


class _Unreachable(_NoRun):
    """An executor whose ``connect`` fails, as Ray's does for an unreachable cluster."""

    def connect(self) -> None:
        raise ConnectionError("cannot reach the Ray cluster at 127.0.0.1:1")


def test_an_executor_that_cannot_connect_fails_before_any_write(tmp_path: Path) -> None:
    executor = _Unreachable()
    with pytest.raises(ConnectionError, match=r"127\.0\.0\.1:1"):
        run_sweep(experiment_runs(SMOKE, "smoke"), tmp_path / "out", executor=executor)
    assert not (tmp_path / "out").exists() and executor.calls == 0


HOLD = """
import sys, time
from d2cbrl.io import run_folder_lock
with run_folder_lock(sys.argv[1]):
    print("locked", flush=True)
    time.sleep(60)
"""


def test_a_run_folder_in_use_by_another_process_is_reported_and_left_alone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    runs = experiment_runs(SMOKE, "smoke")
    busy = tmp_path / SMOKE / runs[1].run_id  # e.g. an orphaned Ray worker still writing it
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(busy)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline() == "locked\n"
        monkeypatch.setattr(d2cbrl.io, "LOCK_WAIT_S", 0.3)
        result = _sweep(tmp_path)
    finally:
        holder.kill()
        holder.wait()
    assert [o.status for o in result.outcomes] == ["finished", "failed", "finished"]
    error = result.outcomes[1].error
    assert error is not None and "in use by another process" in error
    assert sorted(p.name for p in busy.iterdir()) == [".lock"]  # nothing written, no error.txt
    assert _sweep(tmp_path).ok  # once the other writer is gone, a rerun completes it


# -- several runs per process (train_many) ----------------------------------------------------


def test_runs_per_process_gives_the_same_results(tmp_path: Path, reference: Callable) -> None:
    result = _sweep(tmp_path, runs_per_process=2)
    assert result.ok and [o.status for o in result.outcomes] == ["finished"] * 3
    assert all(o.seconds is not None and o.seconds > 0 for o in result.outcomes)
    assert_same_results(tmp_path, reference(SMOKE), SMOKE)


def test_a_failing_run_of_a_lane_is_recorded_and_its_lane_mates_finish(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, reference: Callable
) -> None:
    _patch_run_episode(monkeypatch, "dqn_sh_cbr", 3, ValueError("boom at episode 3"))
    result = _sweep(tmp_path, checkpoint_every=2, runs_per_process=3)
    assert [o.status for o in result.outcomes] == ["finished", "failed", "finished"]
    failed = result.failed[0]
    assert failed.error == "ValueError: boom at episode 3"
    assert (failed.run_dir / "error.txt").read_text().startswith("ValueError: boom")
    assert (failed.run_dir / "checkpoint.pt").exists()
    monkeypatch.undo()
    again = _sweep(tmp_path, checkpoint_every=2, runs_per_process=3)
    assert [o.status for o in again.outcomes] == ["skipped", "finished", "skipped"]
    assert not (failed.run_dir / "error.txt").exists()
    assert_same_results(tmp_path, reference(SMOKE), SMOKE)


def test_lanes_deal_runs_to_the_workers_in_start_order() -> None:
    from d2cbrl.experiments.sweep import _lanes, _Task

    tasks = [_Task(i, None, Path("x"), None) for i in range(7)]  # type: ignore[arg-type]
    positions = [[t.position for t in lane.tasks] for lane in _lanes(tasks, 4, workers=2)]
    assert positions == [[0, 2, 4, 6], [1, 3, 5]]
    positions = [[t.position for t in lane.tasks] for lane in _lanes(tasks, 3, workers=None)]
    assert positions == [[0, 3, 6], [1, 4], [2, 5]]  # Ray: ceil(7 / 3) lanes
    assert [len(lane.tasks) for lane in _lanes(tasks[:1], 4, workers=8)] == [1]
    assert all(lane.concurrent == 3 for lane in _lanes(tasks, 3, workers=None))


def test_runs_per_process_must_be_positive(tmp_path: Path) -> None:
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match="runs_per_process"):
            _sweep(tmp_path, runs_per_process=bad)
    assert not (tmp_path / SMOKE).exists()


def _twice(experiment: str = "also") -> list[Any]:
    """exp1-coords' smoke runs, and the same runs again as those of a second experiment."""
    runs = experiment_runs(SMOKE, "smoke")
    return runs + [dataclasses.replace(run, experiment=experiment) for run in runs]


def test_a_run_in_two_experiments_is_trained_once_and_copied(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    trained: list[str] = []
    real = training.train

    def counted(config: TrainConfig, **kwargs: Any) -> Any:
        trained.append(config.run_id())
        return real(config, **kwargs)

    monkeypatch.setattr(training, "train", counted)
    runs = _twice()
    result = run_sweep(runs, tmp_path, executor=SerialExecutor(), progress=False)
    assert result.ok and [o.status for o in result.outcomes] == ["finished"] * 6
    assert sorted(trained) == sorted(r.run_id for r in runs[:3])  # each once
    for run in runs[:3]:
        here, there = tmp_path / SMOKE / run.run_id, tmp_path / "also" / run.run_id
        for name in ("config.json", "episodes.csv", "model.pt", "summary.json"):
            assert (there / name).read_bytes() == (here / name).read_bytes(), name
    assert result.outcomes[3].summary == result.outcomes[0].summary

    # A later sweep copies a run that finished in the other experiment, without a worker.
    lost = tmp_path / "also" / runs[4].run_id
    for path in lost.iterdir():
        path.unlink()
    trained.clear()
    again = run_sweep(runs, tmp_path, executor=SerialExecutor(), progress=False)
    assert [o.status for o in again.outcomes] == ["skipped"] * 6 and not trained
    assert (lost / "summary.json").read_bytes() == (
        tmp_path / SMOKE / runs[4].run_id / "summary.json"
    ).read_bytes()


def test_a_failing_run_fails_in_every_experiment_that_shares_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _patch_run_episode(monkeypatch, "dqn_sh_cbr", 3, ValueError("boom at episode 3"))
    result = run_sweep(_twice(), tmp_path, executor=SerialExecutor(), progress=False)
    assert [o.status for o in result.outcomes] == ["finished", "failed", "finished"] * 2
    assert result.outcomes[4].error == (
        "the same run in exp1-coords failed: ValueError: boom at episode 3"
    )
    assert not (result.outcomes[4].run_dir / "summary.json").exists()
