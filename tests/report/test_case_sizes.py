"""The report's memory sizes count each environment's own view channels: 4 on ShiftGrid,
3 on POGEMA (a case problem is the ``(C, F, F)`` view, plus coordinates)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from d2cbrl.cbr import case_bytes, make_problem, problem_bytes
from d2cbrl.config import TrainConfig
from d2cbrl.env import env_spec, make_env
from d2cbrl.env.factory import view_channels
from d2cbrl.learners import problem_size
from d2cbrl.report.measures import METRICS
from d2cbrl.results import RunFolder

needs_pogema = pytest.mark.skipif(
    importlib.util.find_spec("pogema") is None, reason="needs the pogema extra"
)


def _stored_run(config: TrainConfig, stored_cases: int) -> RunFolder:
    summary = {"stored_cases": stored_cases}
    return RunFolder(Path("x"), "exp", config.run_id(), config, summary, None)


@pytest.mark.parametrize(
    ("changes", "channels"),
    [
        ({}, 4),
        ({"env.global_coords": True}, 4),
        pytest.param({"env.kind": "pogema"}, 3, marks=needs_pogema),
        pytest.param({"env.kind": "pogema", "env.global_coords": True}, 3, marks=needs_pogema),
    ],
)
def test_case_sizes_follow_the_environments_view_channels(
    changes: dict[str, object], channels: int
) -> None:
    config = TrainConfig().replace(**{"env.view_size": 9, **changes})
    spec = env_spec(make_env(config.env))
    assert view_channels(config.env) == spec.view_channels == channels  # class = spaces
    coords = config.env.global_coords
    expected = channels * 81 + (16 if coords else 0)
    assert problem_bytes(channels, 9, coords) == problem_size(spec) == expected
    view = make_env(config.env).reset(seed=0)[0]["agent_0"]
    assert len(make_problem(view["view"], view.get("position"))) == expected  # what is stored
    run = _stored_run(config, stored_cases=10)
    assert METRICS["stored_kib"].per_run(run) == pytest.approx(10 * (expected + 40) / 1024)


def test_a_pogema_case_is_smaller_than_a_shift_grid_case() -> None:
    assert case_bytes(4, 9, False) == 364 and case_bytes(3, 9, False) == 283
    assert problem_bytes(4, 9, True) == 340 and problem_bytes(3, 9, True) == 259
