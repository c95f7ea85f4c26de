"""``env.kind``: ShiftGrid or POGEMA, each with its own validated fields; run ids unchanged."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from d2cbrl.cli import main
from d2cbrl.config import PogemaConfig, TrainConfig
from tiny_configs import tiny

ROOT = Path(__file__).resolve().parents[1]
HAS_POGEMA = importlib.util.find_spec("pogema") is not None
POGEMA = {"env.kind": "pogema", "env.grid_size": 30, "env.n_obstacles": 20}


def test_every_committed_run_keeps_its_id_and_folder() -> None:
    configs = sorted(ROOT.glob("results/*/*/*/config.json"))
    assert len(configs) > 100
    for path in configs:
        stored = json.loads(path.read_text())
        config = TrainConfig.from_dict(stored["config"])
        assert config.env.kind == "shift_grid" and config.env.pogema == PogemaConfig()
        assert config.run_id() == path.parent.name == stored["run_id"], path


def test_the_pogema_section_enters_the_run_id_only_for_pogema() -> None:
    before = tiny("d2cbrl").to_dict()
    del before["env"]["kind"], before["env"]["pogema"]  # a config.json from before they existed
    assert TrainConfig.from_dict(before).run_id() == tiny("d2cbrl").run_id()
    shared = tiny("d2cbrl", **POGEMA, **{"env.pogema.targets": "shared"})
    own = tiny("d2cbrl", **POGEMA)
    assert len({shared.run_id(), own.run_id(), tiny("d2cbrl").run_id()}) == 3
    assert TrainConfig.from_dict(shared.to_dict()) == shared


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"env.kind": "gridworld"}, "env.kind must be one of shift_grid, pogema"),
        ({"env.pogema.density": 0.1}, "env.pogema.density applies to env.kind=pogema only"),
        ({"env.pogema.targets": "shared"}, "env.pogema.targets applies to env.kind=pogema"),
        (
            {"env.kind": "pogema", "env.grid_size": 12},
            "env.grid_size applies to env.kind=shift_grid",
        ),
        (
            {"env.kind": "pogema", "env.shift_schedule": "target_only"},
            "env.shift_schedule applies to env.kind=shift_grid",
        ),
        ({"env.pogema.density": 1.0}, "env.pogema.density must be in [0, 1)"),
        ({"env.pogema.height": 1}, "env.pogema.height must be ≥ 2"),
        (
            {"env.pogema.map": "...\n...", "env.pogema.width": 8},
            "env.pogema.width applies to random",
        ),
        ({"env.pogema.wind": 3}, "unknown config field env.pogema.wind"),
    ],
)
def test_bad_environment_fields_are_errors_naming_the_field(changes, message) -> None:
    with pytest.raises(ValueError) as error:
        tiny("d2cbrl", **{"env.grid_size": 30, "env.n_obstacles": 20, **changes})
    assert message in str(error.value)


def test_a_field_of_the_other_kind_in_config_json_is_an_error_naming_it() -> None:
    data = tiny("idqn").to_dict()
    data["env"]["kind"] = "pogema"
    data["env"]["grid_size"] = 12
    with pytest.raises(ValueError, match=r"env\.grid_size applies to env\.kind=shift_grid"):
        TrainConfig.from_dict(data)


@pytest.mark.skipif(HAS_POGEMA, reason="the message for a missing pogema package")
def test_pogema_without_its_extra_says_how_to_install_it_before_anything_is_written(
    tmp_path: Path,
) -> None:
    from d2cbrl.experiments import SerialExecutor, run_sweep
    from d2cbrl.training import train

    # A POGEMA config is checked without the package (so that its committed runs report
    # anywhere): its rules still hold, and training asks for the package first.
    config = TrainConfig().replace(**{"env.kind": "pogema", "env.pogema.targets": "shared"})
    assert TrainConfig.from_dict(config.to_dict()) == config
    with pytest.raises(ValueError, match="view_size must be odd"):
        config.replace(**{"env.view_size": 8})
    with pytest.raises(ValueError, match=r"pip install 'd2cbrl\[pogema\]'"):
        train(config, out_dir=tmp_path)
    from d2cbrl.catalog import RunSpec

    spec = RunSpec("exp-x", "quick", {}, config)
    with pytest.raises(ValueError, match=r"pip install 'd2cbrl\[pogema\]'"):
        run_sweep([spec], tmp_path, executor=SerialExecutor(), progress=False)
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--env-kind", "pogema", "--grid", "12"], "env.grid_size applies to env.kind=shift_grid"),
        (["--pogema-density", "0.2"], "env.pogema.density applies to env.kind=pogema only"),
        (["--env-kind", "mujoco"], "--env-kind"),
    ],
)
def test_the_cli_names_the_field_and_writes_nothing(flags, message, tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--episodes", "1", "--out", str(tmp_path), *flags])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "d2cbrl train: error" in err and message in err
    assert not any(tmp_path.iterdir())
