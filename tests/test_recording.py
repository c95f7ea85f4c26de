"""Recorded episodes: the GIF and step trace of an episode as it was trained, and nothing else
about the run changed."""

from __future__ import annotations

import csv
import itertools
from pathlib import Path

import pytest
from PIL import Image

from d2cbrl import train
from d2cbrl.cli import main
from d2cbrl.env import ShiftGrid
from d2cbrl.episodes import read_episodes_csv
from d2cbrl.observers import Observer
from d2cbrl.recording import STEP_COLUMNS
from gif_frames import frames_given
from tiny_configs import tiny

RESULT_FILES = ("episodes.csv", "summary.json", "model.pt")


def _trace(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("algo", ["d2cbrl", "idqn"])
def test_recording_changes_no_result_and_the_trace_adds_up_to_the_episode_rows(
    tmp_path: Path, algo: str
) -> None:
    config = tiny(algo)
    train(config, out_dir=tmp_path / "plain")
    train(config, out_dir=tmp_path / "recorded", record_episodes=[1, 4])
    plain, recorded = (tmp_path / d / config.run_id() for d in ("plain", "recorded"))
    for name in RESULT_FILES:  # weights too: rendering draws from no random stream
        assert (plain / name).read_bytes() == (recorded / name).read_bytes(), name
    folder = recorded / "recordings"
    assert sorted(p.name for p in folder.iterdir()) == [
        "episode_1.gif",
        "episode_1_steps.csv",
        "episode_4.gif",
        "episode_4_steps.csv",
    ]
    rows = read_episodes_csv(recorded / "episodes.csv")
    for episode in (1, 4):
        steps = _trace(folder / f"episode_{episode}_steps.csv")
        assert tuple(steps[0]) == STEP_COLUMNS
        for row in (r for r in rows if r["episode"] == episode):
            mine = [s for s in steps if int(s["agent"]) == row["agent"]]
            assert len(mine) == row["length"]
            assert [int(s["step"]) for s in mine] == list(range(row["length"]))
            assert sum(float(s["reward"]) for s in mine) == pytest.approx(row["return"])
            assert sum(int(s["collision"]) for s in mine) == row["collisions"]
            assert sum(int(s["reached_target"]) for s in mine) == row["success"]
            sources = [s["source"] for s in mine]
            assert sources.count("case") == row["n_case"]
            assert sources.count("dqn") == row["n_dqn"]
            assert sources.count("random") == row["n_random"]
            for before, after in itertools.pairwise(mine):  # a path: cells chain up
                assert (before["next_row"], before["next_col"]) == (after["row"], after["col"])
        with Image.open(folder / f"episode_{episode}.gif") as gif:
            assert gif.format == "GIF" and gif.n_frames >= 2
        steps_taken = max(r["length"] for r in rows if r["episode"] == episode)
        assert frames_given(folder / f"episode_{episode}.gif") == steps_taken + 1  # reset + steps
        assert {s["action"] for s in steps} <= {"up", "down", "left", "right"}


def test_bad_episodes_to_record_are_refused_before_anything_is_written(tmp_path: Path) -> None:
    config = tiny()
    with pytest.raises(ValueError, match="episode 6 is not in the run"):
        train(config, out_dir=tmp_path, record_episodes=[6])
    with pytest.raises(ValueError, match="record_episodes needs out_dir"):
        train(config, record_episodes=[0])
    with pytest.raises(ValueError, match="must hold episode indices"):
        train(config, out_dir=tmp_path, record_episodes=["1"])  # type: ignore[list-item]
    assert not any(tmp_path.iterdir())


def test_the_cli_records_episodes_and_names_itself_in_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tiny_args = ["--grid", "8", "--view", "5", "--obstacles", "4", "--episodes", "4"]
    tiny_args += ["--max-steps", "30", "--batch-size", "8", "--learning-starts", "16"]
    tiny_args += ["--no-progress", "--out", str(tmp_path)]
    for bad in ("1,x", "-1", "9"):
        with pytest.raises(SystemExit) as exit_:
            main(["train", *tiny_args, "--record-episodes", bad])
        assert exit_.value.code == 2
        assert "d2cbrl train: error:" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())
    assert main(["train", *tiny_args, "--record-episodes", "0,3"]) == 0
    (run_dir,) = tmp_path.iterdir()
    assert sorted(p.name for p in (run_dir / "recordings").glob("*.gif")) == [
        "episode_0.gif",
        "episode_3.gif",
    ]


def test_an_environment_without_frames_is_refused_before_anything_is_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Recordings, ``--gif`` and observers that need frames name their option when the run's
    environment cannot draw ``rgb_array`` frames, and no run folder (lock, config) appears."""
    monkeypatch.setitem(ShiftGrid.metadata, "render_modes", ["ansi"])  # an env without frames
    config = tiny()
    with pytest.raises(ValueError, match=r"record_episodes needs an environment that draws rgb"):
        train(config, out_dir=tmp_path, record_episodes=[0])

    class NeedsFrames(Observer):
        needs_frames = True

    with pytest.raises(ValueError, match=r"observers \(one needs frames\) needs an environment"):
        train(config, out_dir=tmp_path, observers=[NeedsFrames()])
    tiny_args = ["--grid", "8", "--view", "5", "--obstacles", "4", "--episodes", "4"]
    tiny_args += ["--no-progress", "--out", str(tmp_path)]
    for option in (["--record-episodes", "0"], ["--gif", str(tmp_path / "final.gif")]):
        with pytest.raises(SystemExit) as exit_:
            main(["train", *tiny_args, *option])
        assert exit_.value.code == 2
        assert f"{option[0]} needs an environment that draws rgb_array frames" in (
            capsys.readouterr().err
        )
    assert not any(tmp_path.iterdir())
