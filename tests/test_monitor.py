"""--tensorboard: per-agent and team scalars of every episode, read back from the event files."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import d2cbrl.training as training
from d2cbrl import train
from d2cbrl.catalog import experiment_runs
from d2cbrl.cli import main
from d2cbrl.experiments.executors import SerialExecutor
from d2cbrl.experiments.sweep import run_sweep
from d2cbrl.monitor import AGENT_COLUMNS, TEAM_SCALARS
from tiny_configs import tiny

EXTRA = "pip install 'd2cbrl[tensorboard]'"


def _scalars(log_dir: Path) -> dict[str, list[tuple[int, float]]]:
    """Every scalar tag of the TensorBoard run in ``log_dir`` → its (step, value)s."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(log_dir), size_guidance={"scalars": 0})  # 0: keep all
    events.Reload()
    return {
        tag: [(e.step, e.value) for e in events.Scalars(tag)] for tag in events.Tags()["scalars"]
    }


def _episodes_csv(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "episodes.csv", newline="") as f:
        return list(csv.DictReader(f))


def _by_episode(rows: list[dict[str, str]], column: str, agent: int | None = None) -> list[Any]:
    """``column`` per episode: agent ``agent``'s value, or every agent's (a list)."""
    episodes = sorted({int(r["episode"]) for r in rows})
    per = [[float(r[column]) for r in rows if int(r["episode"]) == e] for e in episodes]
    return per if agent is None else [values[agent] for values in per]


def _values(series: list[tuple[int, float]]) -> list[float]:
    return [value for _, value in series]


def test_scalars_equal_the_episode_rows_and_change_nothing(tmp_path: Path) -> None:
    config = tiny()
    plain = train(config, out_dir=tmp_path / "plain")
    result = train(config, out_dir=tmp_path / "runs", tensorboard=tmp_path / "tb")
    for name in ("episodes.csv", "summary.json"):
        assert (result.run_dir / name).read_bytes() == (plain.run_dir / name).read_bytes()

    scalars = _scalars(tmp_path / "tb" / result.run_id)
    n_agents = config.env.n_agents
    expected = {f"agent{i}/{c}" for i in range(n_agents) for c in AGENT_COLUMNS}
    expected |= {f"team/{name}" for name in TEAM_SCALARS}
    assert set(scalars) == expected
    for tag, series in scalars.items():  # one value per episode, the episode as step
        assert [step for step, _ in series] == list(range(config.episodes)), tag

    rows = _episodes_csv(result.run_dir)
    approx = pytest.approx  # the event file holds float32
    for i in range(n_agents):
        for column in ("return", "success", "case_base_size", "n_case", "epsilon_dqn"):
            assert _values(scalars[f"agent{i}/{column}"]) == approx(
                _by_episode(rows, column, i), rel=1e-6
            ), (i, column)
    every = {c: _by_episode(rows, c) for c in ("success", "return", "length", "messages_sent")}
    assert _values(scalars["team/success"]) == approx([sum(v) / len(v) for v in every["success"]])
    assert _values(scalars["team/return"]) == approx([sum(v) / len(v) for v in every["return"]])
    assert _values(scalars["team/length"]) == approx([sum(v) / len(v) for v in every["length"]])
    assert _values(scalars["team/messages_sent"]) == approx(
        [sum(v) for v in every["messages_sent"]]
    )
    assert _values(scalars["team/case_base_size"]) == approx(
        _by_episode(rows, "team_case_base_size", 0)
    )
    assert max(_values(scalars["team/case_base_size"])) > 0  # the tiny D²CBRL run stores cases


def test_a_resumed_run_appends_each_episode_once(tmp_path: Path, monkeypatch) -> None:
    config = tiny(episodes=7)
    real = training.Episode

    class Killed(Exception):
        pass

    def dies_at_episode_5(env, learner, episode, **kwargs):
        if episode == 5:
            raise Killed
        return real(env, learner, episode, **kwargs)

    monkeypatch.setattr(training, "Episode", dies_at_episode_5)
    with pytest.raises(Killed):  # logged episodes 0-4; its last checkpoint is at episode 4
        train(config, out_dir=tmp_path / "runs", checkpoint_every=2, tensorboard=tmp_path / "tb")
    monkeypatch.setattr(training, "Episode", real)
    result = train(
        config,
        out_dir=tmp_path / "runs",
        checkpoint_every=2,
        resume=True,
        tensorboard=tmp_path / "tb",
    )
    log_dir = tmp_path / "tb" / result.run_id
    assert len(list(log_dir.glob("events.out.tfevents.*"))) == 2  # the writer closed on error
    returns = _scalars(log_dir)["agent0/return"]
    assert [step for step, _ in returns] == list(range(7))  # episode 4 once (purged, rewritten)
    assert _values(returns) == pytest.approx(
        _by_episode(_episodes_csv(result.run_dir), "return", 0), rel=1e-6
    )


def test_a_sweep_writes_one_tensorboard_run_per_run(tmp_path: Path) -> None:
    runs = experiment_runs("exp1-coords", "smoke")
    result = run_sweep(
        runs,
        tmp_path / "out",
        executor=SerialExecutor(),
        progress=False,
        tensorboard=tmp_path / "tb",
    )
    assert result.ok
    folders = sorted(p.name for p in (tmp_path / "tb" / "exp1-coords").iterdir())
    assert folders == sorted(run.run_id for run in runs)
    for run in runs:
        scalars = _scalars(tmp_path / "tb" / "exp1-coords" / run.run_id)
        assert len(scalars["team/success"]) == run.config.episodes

    # the CLI, each worker training its runs in lockstep (train_many: a writer per run)
    code = main(
        [
            "sweep",
            "exp1-coords",
            "--profile",
            "smoke",
            "--executor",
            "serial",
            "--runs-per-process",
            "3",
            "--out",
            str(tmp_path / "lanes"),
            "--tensorboard",
            str(tmp_path / "tb-lanes"),
            "--no-progress",
        ]
    )
    assert code == 0
    for run in runs:
        scalars = _scalars(tmp_path / "tb-lanes" / "exp1-coords" / run.run_id)
        assert (
            scalars["team/return"]
            == _scalars(tmp_path / "tb" / "exp1-coords" / run.run_id)["team/return"]
        )


@pytest.fixture
def no_tensorboard(monkeypatch: pytest.MonkeyPatch) -> None:
    """As if the tensorboard package were not installed."""
    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", None)


@pytest.mark.usefixtures("no_tensorboard")
def test_without_the_package_nothing_is_trained_and_the_error_names_the_extra(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(ImportError, match=r"d2cbrl\[tensorboard\]"):
        train(tiny(), out_dir=tmp_path / "runs", tensorboard=tmp_path / "tb")
    with pytest.raises(ImportError, match=r"d2cbrl\[tensorboard\]"):
        run_sweep(
            experiment_runs("exp1-coords", "smoke"),
            tmp_path / "out",
            executor=SerialExecutor(),
            progress=False,
            tensorboard=tmp_path / "tb",
        )
    assert not (tmp_path / "runs").exists() and not (tmp_path / "out").exists()

    for argv, command in (
        (["train", "--episodes", "2", "--out", str(tmp_path / "runs")], "train"),
        (["sweep", "exp1-coords", "--profile", "smoke", "--out", str(tmp_path / "out")], "sweep"),
    ):
        with pytest.raises(SystemExit) as exit_info:
            main([*argv, "--tensorboard", str(tmp_path / "tb"), "--no-progress"])
        assert exit_info.value.code == 2
        err = capsys.readouterr().err
        assert f"d2cbrl {command}: error: " in err and EXTRA in err
    assert not (tmp_path / "runs").exists() and not (tmp_path / "out").exists()
    assert not (tmp_path / "tb").exists()


def test_d2cbrl_imports_without_loading_tensorboard() -> None:
    code = (
        "import sys; import d2cbrl, d2cbrl.cli, d2cbrl.training, d2cbrl.experiments.sweep; "
        "assert 'torch.utils.tensorboard' not in sys.modules and 'tensorboard' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
