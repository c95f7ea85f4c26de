"""Training on POGEMA maps end to end: the Python API and the CLI (needs the pogema extra)."""

from __future__ import annotations

import filecmp
import json
from pathlib import Path

import pytest

pytest.importorskip("pogema")

from d2cbrl.cli import main  # after the importorskip
from d2cbrl.config import TrainConfig
from d2cbrl.env.pogema import ACTION_NAMES
from d2cbrl.training import train
from gif_frames import frames_given

TINY_POGEMA = {
    "episodes": 4,
    "seed": 1,
    "env.kind": "pogema",
    "env.n_agents": 3,
    "env.view_size": 5,
    "env.shift_every": 2,
    "env.max_steps": 30,
    "env.pogema.height": 10,
    "env.pogema.width": 12,
    "env.pogema.density": 0.2,
    "dqn.batch_size": 8,
    "dqn.replay_capacity": 500,
    "dqn.learning_starts": 16,
    "dqn.target_update_every": 20,
}


def pogema_config(algo: str, **changes: object) -> TrainConfig:
    return TrainConfig().replace(algo=algo, **{**TINY_POGEMA, **changes})


@pytest.mark.parametrize(
    ("algo", "targets"),
    [
        ("idqn", "per_agent"),
        ("d2cbrl", "per_agent"),
        ("d2cbrl", "shared"),
        ("dqn_sh_cbr", "shared"),
        ("param_sharing", "per_agent"),
    ],
)
def test_training_on_pogema_is_a_pure_function_of_the_config(
    algo: str, targets: str, tmp_path: Path
) -> None:
    config = pogema_config(algo, **{"env.pogema.targets": targets})
    first = train(config, out_dir=tmp_path / "a")
    second = train(config, out_dir=tmp_path / "b")
    assert first.run_dir is not None and second.run_dir is not None
    assert filecmp.cmp(first.run_dir / "episodes.csv", second.run_dir / "episodes.csv", False)
    rows = first.episodes
    assert len(rows) == 4 * 3
    assert {r["layout"] for r in rows} == {0, 1}
    assert all(r["shortest_path"] > 0 for r in rows)
    assert any(r["n_dqn"] > 0 or r["n_case"] > 0 for r in rows[-3:])
    stored = json.loads((first.run_dir / "config.json").read_text())["config"]
    assert TrainConfig.from_dict(stored) == config
    other = train(config.replace(seed=2))
    assert [r["shortest_path"] for r in other.episodes] != [r["shortest_path"] for r in rows]


def test_the_cli_trains_on_a_fixed_ascii_map(tmp_path: Path) -> None:
    code = main(
        [
            "train",
            "--env-kind",
            "pogema",
            "--algo",
            "d2cbrl",
            "--episodes",
            "2",
            "--agents",
            "2",
            "--view",
            "5",
            "--max-steps",
            "20",
            "--global-coords",
            "--pogema-map",
            "...... .##... ...... ...#..",
            "--pogema-targets",
            "shared",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    (run_dir,) = tmp_path.iterdir()
    config = json.loads((run_dir / "config.json").read_text())["config"]
    assert config["env"]["kind"] == "pogema" and config["env"]["pogema"]["targets"] == "shared"
    assert (run_dir / "summary.json").exists()


def test_a_bad_pogema_map_is_a_cli_error_before_anything_is_written(tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--env-kind", "pogema", "--pogema-map", "..x", "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    assert "env.pogema.map" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_agent_agent_conflicts_are_counted_per_agent_and_episode_apart_from_collisions(
    tmp_path: Path,
) -> None:
    """Three agents on a 2×3 map block each other often: the rows' ``conflicts`` are the
    steps on which the env reported a ``conflict`` for that agent, never a collision."""
    from d2cbrl.observers import Observer

    seen: dict[tuple[int, int], int] = {}

    class CountConflicts(Observer):
        def episode_started(self, env, episode: int) -> None:
            self.episode = episode

        def step_taken(self, env, outcome) -> None:
            for i, choice in enumerate(outcome.choices):
                if choice is not None:
                    key = (self.episode, i)
                    seen[key] = seen.get(key, 0) + int(outcome.conflict[i])
                    assert not (outcome.conflict[i] and outcome.collision[i])

    config = pogema_config(
        "idqn",
        **{
            "episodes": 6,
            "env.n_agents": 3,
            "env.pogema.height": 32,  # the defaults: a fixed map sets none of the three
            "env.pogema.width": 32,
            "env.pogema.density": 0.3,
            "env.pogema.map": "...\n...",
        },
    )
    result = train(config, observers=[CountConflicts()])
    rows = result.episodes
    assert {(r["episode"], r["agent"]): r["conflicts"] for r in rows} == seen
    assert sum(r["conflicts"] for r in rows) > 0
    assert all(r["conflicts"] <= r["length"] for r in rows)


def test_a_map_of_pogemas_registry_is_trained_on_by_name_and_stored_as_the_map(
    tmp_path: Path, capsys
) -> None:
    from pogema.grid_registry import GRID_STR_REGISTRY, RegisteredGrid

    name = "d2cbrl-test-corridor"
    if name not in GRID_STR_REGISTRY:
        RegisteredGrid(name=name, grid_str="....#.\n......\n.#....")
    args = ["train", "--env-kind", "pogema", "--episodes", "2", "--agents", "2", "--view", "5"]
    assert (
        main([*args, "--max-steps", "10", "--pogema-map-name", name, "--out", str(tmp_path)]) == 0
    )
    (run_dir,) = tmp_path.iterdir()
    stored = json.loads((run_dir / "config.json").read_text())["config"]["env"]["pogema"]
    assert stored["map"] == "....#.\n......\n.#...."
    with pytest.raises(SystemExit) as exit_info:
        main([*args, "--pogema-map-name", "no-such-map", "--out", str(tmp_path / "x")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "--pogema-map-name" in err and "no-such-map" in err and name in err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("targets", ["per_agent", "shared"])
def test_a_recorded_pogema_run_has_a_gif_of_every_step_and_unchanged_files(
    targets: str, tmp_path: Path
) -> None:
    from PIL import Image

    config = pogema_config("d2cbrl", **{"env.pogema.targets": targets})
    train(config, out_dir=tmp_path / "plain")
    recorded = train(config, out_dir=tmp_path / "recorded", record_episodes=[1, 3])
    plain_dir = tmp_path / "plain" / config.run_id()
    assert recorded.run_dir is not None
    for name in ("episodes.csv", "summary.json", "model.pt"):  # rendering draws no randomness
        assert (plain_dir / name).read_bytes() == (recorded.run_dir / name).read_bytes(), name
    folder = recorded.run_dir / "recordings"
    for episode in (1, 3):
        rows = [r for r in recorded.episodes if r["episode"] == episode]
        gif = folder / f"episode_{episode}.gif"
        assert frames_given(gif) == max(r["length"] for r in rows) + 1  # the reset + each step
        with Image.open(gif) as image:
            assert image.size == (12 * 32 + 1, 10 * 32 + 1)  # (width, height) of the 10 × 12 map
        trace = (folder / f"episode_{episode}_steps.csv").read_text().splitlines()
        actions = {line.split(",")[7] for line in trace[1:]}
        assert actions <= set(ACTION_NAMES) and len(trace) - 1 == sum(r["length"] for r in rows)
