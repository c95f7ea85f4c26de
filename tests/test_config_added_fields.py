"""Config fields added after runs were published: ``cbr.max_cases`` and
``env.shift_schedule``. At their defaults they leave every run id unchanged; set, they reach
the component that reads them."""

import numpy as np
import pytest

from d2cbrl.cli import _build_parser, config_from_args
from d2cbrl.config import TrainConfig
from d2cbrl.env import DriftObstacles, FullResample, ObstaclesOnly, TargetOnly
from d2cbrl.learners import make_learner
from d2cbrl.runs import run_streams
from d2cbrl.training import make_env
from tiny_configs import tiny

#: Run ids computed before the fields existed (main at 704aa51): they must not move.
PUBLISHED_IDS = {"default": "f5ef68ee9763", "tiny d2cbrl": "851ad8ba2698"}


def _config_from(flags: list[str]) -> TrainConfig:
    return config_from_args(_build_parser().parse_args(["train", *flags]))


def test_defaults_keep_the_published_run_ids() -> None:
    assert TrainConfig().run_id() == PUBLISHED_IDS["default"]
    assert tiny("d2cbrl").run_id() == PUBLISHED_IDS["tiny d2cbrl"]
    old = TrainConfig().to_dict()
    del old["cbr"]["max_cases"], old["env"]["shift_schedule"]  # a config.json from before
    assert TrainConfig.from_dict(old) == TrainConfig()
    assert "max_cases" in TrainConfig().to_dict()["cbr"]  # config.json still holds them


@pytest.mark.parametrize("changes", [{"cbr.max_cases": 50}, {"env.shift_schedule": "target_only"}])
def test_a_set_added_field_enters_the_run_id(changes: dict) -> None:
    assert TrainConfig().replace(**changes).run_id() != TrainConfig().run_id()


def test_flags_parse_and_bad_values_name_the_field() -> None:
    config = _config_from(["--max-cases", "20", "--shift-schedule", "drift_obstacles"])
    assert config.cbr.max_cases == 20 and config.env.shift_schedule == "drift_obstacles"
    with pytest.raises(ValueError, match=r"cbr\.max_cases"):
        TrainConfig().replace(**{"cbr.max_cases": 0})
    with pytest.raises(ValueError, match=r"env\.shift_schedule"):
        TrainConfig().replace(**{"env.shift_schedule": "sometimes"})


@pytest.mark.parametrize(
    ("name", "kind"),
    [
        ("full_resample", FullResample),
        ("target_only", TargetOnly),
        ("obstacles_only", ObstaclesOnly),
        ("drift_obstacles", DriftObstacles),
    ],
)
def test_shift_schedule_reaches_the_environment(name: str, kind: type) -> None:
    env = make_env(tiny("d2cbrl", **{"env.shift_schedule": name}))
    assert type(env.shift_schedule) is kind
    env.reset(seed=4)
    first = env.layout
    env.reset(seed=4, options={"episode": 3 * env.shift_every})  # layout 3
    later = env.layout
    same_obstacles = np.array_equal(first.obstacles, later.obstacles)
    assert same_obstacles == (name == "target_only")
    assert (first.target == later.target) == (name in ("obstacles_only", "drift_obstacles"))


def test_max_cases_reaches_every_case_base() -> None:
    for algo in ("dqn_sh_cbr", "d2cbrl"):
        learner = make_learner(tiny(algo, **{"cbr.max_cases": 7}), run_streams(0)[1])
        memory = learner.memory
        bases = [memory.case_base] if algo == "dqn_sh_cbr" else memory.case_bases  # type: ignore[attr-defined]
        assert [b.max_cases for b in bases] == [7] * len(bases)
