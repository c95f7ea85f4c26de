"""The `d2cbrl` command: help, validation of every flag, train and render."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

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
