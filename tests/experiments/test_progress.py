"""A sweep's progress: episodes of all runs (running ones as they go), ETA, a line per run."""

from __future__ import annotations

import io
import os
import re
import time
from pathlib import Path
from typing import Any

import pytest

import d2cbrl.training as training
from d2cbrl.catalog import experiment_runs
from d2cbrl.episodes import EPISODE_COLUMNS
from d2cbrl.experiments.executors import SerialExecutor
from d2cbrl.experiments.progress import EpisodeCounter, SweepProgress
from d2cbrl.experiments.sweep import run_sweep

SMOKE = "exp1-coords"  # 3 runs of 6 episodes, 2 agents: 18 episodes in all


def _rows(episodes: range, n_agents: int = 2) -> str:
    return "".join(
        ",".join(str(e) if c == "episode" else "0" for c in EPISODE_COLUMNS) + "\n"
        for e in episodes
        for _ in range(n_agents)
    )


def test_the_counter_reads_appends_rewrites_and_half_lines(tmp_path: Path) -> None:
    path = tmp_path / "episodes.csv"
    counter = EpisodeCounter(path, n_agents=2)
    assert counter.episodes() == 0  # not there yet
    path.write_text(",".join(EPISODE_COLUMNS) + "\n")
    assert counter.episodes() == 0
    with path.open("a") as stream:
        stream.write(_rows(range(3)))
    assert counter.episodes() == 3
    first, second = _rows(range(3, 4)).splitlines(keepends=True)
    with path.open("a") as stream:
        stream.write(first + second[:5])  # one agent's row, and half of the other's
    assert counter.episodes() == 3  # an episode counts once all its agents' rows are in
    with path.open("a") as stream:
        stream.write(second[5:])
    assert counter.episodes() == 4
    tmp = tmp_path / "new.csv"  # a resume rewrites the file from the checkpoint's rows
    tmp.write_text(",".join(EPISODE_COLUMNS) + "\n" + _rows(range(2)))
    os.replace(tmp, path)
    assert counter.episodes() == 2


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_on_a_terminal_a_bar_counts_the_episodes_of_all_runs(tmp_path: Path) -> None:
    runs = experiment_runs(SMOKE, "smoke")
    dirs = [tmp_path / run.run_id for run in runs]
    dirs[1].mkdir()
    (dirs[1] / "episodes.csv").write_text(",".join(EPISODE_COLUMNS) + "\n" + _rows(range(4)))
    screen = _Terminal()
    shown = SweepProgress(runs, dirs, {0}, label="sweep x", stream=screen, poll=0.01)
    shown.start()  # run 0 finished before (6), run 1 resumes at episode 4
    time.sleep(0.1)
    shown.close()
    bar = screen.getvalue()
    assert "\r" in bar and "10/18" in bar and "ep" in bar


def _slow_episodes(monkeypatch: pytest.MonkeyPatch, seconds: float) -> None:
    real = training.Episode

    def slow(*args: Any, **kwargs: Any) -> Any:
        time.sleep(seconds)
        return real(*args, **kwargs)

    monkeypatch.setattr(training, "Episode", slow)


def test_off_a_terminal_plain_lines_count_running_runs_as_they_go(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    _slow_episodes(monkeypatch, 0.15)
    runs = experiment_runs(SMOKE, "smoke")
    run_sweep(runs[:1], tmp_path, executor=SerialExecutor(), progress=False)  # finished before
    result = run_sweep(
        runs, tmp_path, executor=SerialExecutor(), progress=True, progress_interval=0.2
    )
    assert result.ok
    captured = capsys.readouterr()
    assert "\r" not in captured.err and "\r" not in captured.out  # clean in CI logs
    counts = [int(n) for n in re.findall(r"sweep exp1-coords: (\d+)/18 episodes", captured.err)]
    assert counts[0] == 6  # the finished run counts fully from the start
    assert counts[-1] == 18 and counts == sorted(counts)
    assert any(n % 6 for n in counts), f"only whole runs were counted: {counts}"
    assert re.search(r"episodes/min, ETA \d", captured.err)
    assert "1 of 3 runs had finished before: skipped" in captured.out
    for run in runs[1:]:  # a line per finished run, with its headline metrics and time
        summary = result.outcomes[runs.index(run)].summary
        assert summary is not None
        line = next(li for li in captured.out.splitlines() if run.run_id in li)
        assert line.startswith(f"finished  {SMOKE}/{run.run_id}  algo={run.config.algo} seed=0")
        assert f"success {summary['success_rate']:.2f}" in line
        assert f"reward {summary['average_reward']:.2f}" in line
        assert f"stored cases {summary['stored_cases']:.2f}" in line
        assert re.search(r"\(\d+ s\)$", line)


def test_no_progress_prints_nothing(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    run_sweep(
        experiment_runs(SMOKE, "smoke")[:1], tmp_path, executor=SerialExecutor(), progress=False
    )
    assert capsys.readouterr() == ("", "")


def test_a_run_copied_from_another_experiment_counts_as_a_run_not_as_episodes(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """The rate and ETA are those of training: a copy adds a run, and no episodes."""
    import dataclasses

    runs = experiment_runs(SMOKE, "smoke")[:1]
    twice = [*runs, dataclasses.replace(runs[0], experiment="also")]
    result = run_sweep(
        twice, tmp_path, executor=SerialExecutor(), progress=True, progress_interval=0.05
    )
    assert result.ok and result.outcomes[1].copied_from == tmp_path / SMOKE / runs[0].run_id
    captured = capsys.readouterr()
    assert "/6 episodes" in captured.err and "/12 episodes" not in captured.err
    assert "2/2 runs finished" in captured.err
    line = next(li for li in captured.out.splitlines() if li.startswith("copied"))
    assert line == (
        f"copied    also/{runs[0].run_id}  algo=idqn seed=0  "
        f"from {tmp_path / SMOKE / runs[0].run_id} (the same run)"
    )
