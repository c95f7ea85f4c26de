"""The `d2cbrl` command: help, validation of every flag, train and render."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

import d2cbrl
from d2cbrl.cli import main

TINY = [
    "--grid",
    "8",
    "--view",
    "5",
    "--obstacles",
    "4",
    "--episodes",
    "4",
    "--shift-every",
    "2",
    "--max-steps",
    "30",
    "--batch-size",
    "8",
    "--replay-capacity",
    "200",
    "--learning-starts",
    "16",
    "--target-update-every",
    "10",
    "--no-progress",
]


@pytest.mark.parametrize("command", [[], ["train"], ["render"]])
def test_help_on_every_subcommand(command: list[str]) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "d2cbrl.cli", *command, "--help"], capture_output=True, text=True
    )
    assert result.returncode == 0
    assert "usage: d2cbrl" in result.stdout
    if command == ["train"]:
        for flag in (
            "--algo",
            "--no-sharing",
            "--agents",
            "--grid",
            "--obstacles",
            "--view",
            "--episodes",
            "--shift-every",
            "--max-steps",
            "--global-coords",
            "--seed",
            "--out",
            "--lr",
            "--gamma",
            "--w-cbr",
            "--delta-zero",
            "--theta-min",
            "--epsilon-d",
            "--drop-prob",
            "--delay",
            "--range-limit",
            "--case-budget",
            "--checkpoint-every",
            "--resume",
            "--tensorboard",
        ):
            assert flag in result.stdout, flag


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--grid", "1"], "grid_size"),
        (["--view", "4"], "view_size"),
        (["--agents", "0"], "n_agents"),
        (["--obstacles", "100"], "obstacle"),
        (["--lr", "-1"], "dqn.lr"),
        (["--lr", "fast"], "--lr"),
        (["--episodes", "x"], "--episodes"),
        (["--algo", "ppo"], "--algo"),
        (["--algo", "idqn", "--no-sharing"], "sharing"),
        (["--drop-prob", "1.5"], "drop_prob"),
        (["--delta-plus", "2"], "delta_plus"),
        (["--checkpoint-every", "0"], "--checkpoint-every"),
    ],
)
def test_bad_flags_exit_2_and_name_the_problem(flags, message, tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["train", *TINY, "--out", str(tmp_path), *flags])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # nothing ran, nothing was written


def test_train_then_render_the_trained_policy(tmp_path: Path, capsys) -> None:
    gif = tmp_path / "policy.gif"
    assert (
        main(["train", *TINY, "--seed", "1", "--out", str(tmp_path / "runs"), "--gif", str(gif)])
        == 0
    )
    out = capsys.readouterr().out
    run_dir = next((tmp_path / "runs").iterdir())
    assert f"run folder: {run_dir}" in out
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["n_episodes"] == 4
    with Image.open(gif) as image:
        assert image.size[0] > 0 and image.n_frames >= 1
    again = tmp_path / "again.gif"
    assert main(["render", "--run", str(run_dir), "--out", str(again)]) == 0
    assert again.read_bytes() == gif.read_bytes()  # the trained policy renders reproducibly


def test_render_random_policy(tmp_path: Path) -> None:
    gif = tmp_path / "episode.gif"
    assert (
        main(["render", "--episodes", "1", "--grid", "6", "--agents", "2", "--out", str(gif)]) == 0
    )
    with Image.open(gif) as image:
        assert image.n_frames > 1


def test_render_unfinished_run_is_a_clear_error(tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit):
        main(["render", "--run", str(tmp_path), "--out", str(tmp_path / "x.gif")])
    assert "is not a run folder" in capsys.readouterr().err


def test_train_resume_with_a_corrupt_checkpoint_says_so_and_keeps_the_rows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from d2cbrl import training

    flags = ["--grid", "8", "--view", "5", "--obstacles", "4", "--episodes", "6"]
    flags += ["--max-steps", "20", "--out", str(tmp_path), "--no-progress"]
    real = training.Episode

    def interrupted(env, learner, episode, **kwargs):  # type: ignore[no-untyped-def]
        if episode == 4:
            raise KeyboardInterrupt
        return real(env, learner, episode, **kwargs)

    monkeypatch.setattr(training, "Episode", interrupted)
    with pytest.raises(KeyboardInterrupt):
        main(["train", *flags, "--checkpoint-every", "2"])
    monkeypatch.setattr(training, "Episode", real)
    (run_dir,) = tmp_path.iterdir()
    rows = (run_dir / "episodes.csv").read_bytes()
    (run_dir / "checkpoint.pt").write_bytes(b"not a checkpoint")
    assert main(["train", *flags, "--resume"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("d2cbrl train: error: ") and "checkpoint.pt is not a valid" in err
    assert "weights_only` set to `False`" not in err  # never advise unpickling
    assert (run_dir / "episodes.csv").read_bytes() == rows  # the finished rows are untouched
    assert not (run_dir / "summary.json").exists()


def test_a_listing_piped_into_a_reader_that_has_stopped_ends_quietly() -> None:
    """``d2cbrl sweep --list | head -1``: no BrokenPipeError traceback once the reader is gone
    (here gone before the first write, so the test does not depend on timing)."""
    read, write = os.pipe()
    os.close(read)
    try:
        done = subprocess.run(
            [sys.executable, "-m", "d2cbrl.cli", "sweep", "exp1-coords", "--list"],
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
            check=False,
            env={**os.environ, "PYTHONPATH": str(Path(d2cbrl.__file__).parents[1])},
        )
    finally:
        os.close(write)
    assert done.returncode == 1
    assert done.stderr == ""
