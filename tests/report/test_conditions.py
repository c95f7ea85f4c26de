"""Reading a results folder: grouping runs into conditions, skipping what is not finished."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from d2cbrl.report.conditions import load_experiment, load_results, paired
from report.synthetic_results import SEEDS, base_config, write_run


def test_finds_every_experiment_and_groups_seeds(results_dir: Path) -> None:
    experiments = {e.name: e for e in load_results(results_dir)}
    assert sorted(experiments) == ["exp1-coords", "exp1-nocoords", "exp2", "exp3"]
    exp1 = experiments["exp1-coords"]
    assert [c.algo for c in exp1.conditions] == ["idqn", "dqn_sh_cbr", "d2cbrl"]  # paper order
    assert [c.label for c in exp1.conditions] == ["IDQN", "DQN_Sh(CBR)", "D²CBRL-DQN"]
    assert all(c.seeds == SEEDS for c in exp1.conditions)
    assert exp1.profile == "smoke"  # from sweep.json
    exp2 = experiments["exp2"]
    assert [c.label for c in exp2.conditions] == [
        "DQN_Sh(CBR), δ⁰=0",
        "DQN_Sh(CBR), δ⁰=0.3",
        "D²CBRL-DQN, δ⁰=0",
        "D²CBRL-DQN, δ⁰=0.3",
    ]
    assert exp2.not_started == 1  # listed in sweep.json, no folder
    exp3 = experiments["exp3"]
    assert exp3.profile is None  # no sweep.json: grouped from config.json alone
    assert len(exp3.conditions) == 8 and exp3.n_finished == 16
    assert exp3.conditions[0].label == "D²CBRL-DQN, N=2, G=10"
    assert exp3.conditions[-1].label == "D²CBRL-DQN (no sharing), N=4, G=15"


def test_unfinished_runs_are_skipped_and_counted(results_dir: Path) -> None:
    exp = load_experiment(results_dir / "exp1-nocoords")
    assert len(exp.unfinished) == 1
    assert exp.n_finished == 6
    assert 7 not in exp.seeds  # the unfinished run's seed


def test_finished_run_with_a_broken_config_is_reported_not_fatal(tmp_path: Path) -> None:
    good = write_run(tmp_path / "exp1-coords", base_config(algo="idqn", seed=0))
    bad = write_run(tmp_path / "exp1-coords", base_config(algo="idqn", seed=1))
    (bad / "config.json").write_text(json.dumps({"run_id": "x", "config": {"algo": "nope"}}))
    exp = load_experiment(tmp_path / "exp1-coords")
    assert exp.n_finished == 1 and exp.conditions[0].runs[0].path == good
    assert [run for run, _ in exp.unreadable] == [bad.name]
    assert "algo" in exp.unreadable[0][1]


def test_a_single_experiment_folder_is_accepted(tmp_path: Path) -> None:
    runs = tmp_path / "runs"  # e.g. the --out folder of a few `d2cbrl train` runs
    for seed in (0, 1):
        write_run(runs, base_config(algo="d2cbrl", seed=seed))
    (experiment,) = load_results(runs)
    assert experiment.name == "runs" and experiment.n_finished == 2


def test_conditions_that_differ_elsewhere_are_told_apart(tmp_path: Path) -> None:
    for episodes in (20, 30):
        write_run(tmp_path / "x", base_config(algo="d2cbrl", seed=0, episodes=episodes))
    (experiment,) = load_results(tmp_path)
    assert [c.label for c in experiment.conditions] == [
        "D²CBRL-DQN, episodes=20",
        "D²CBRL-DQN, episodes=30",
    ]


def test_a_one_factor_sweep_is_labelled_by_each_conditions_own_change(tmp_path: Path) -> None:
    """Where most conditions share a value (the sweep's base setting), a label names only the
    fields in which its condition leaves the base; a field without such a majority is named in
    every label."""
    changes = [
        {},
        {"channel.delay": 5},
        {"channel.drop_prob": 0.25},
        {"channel.drop_prob": 0.5},
        {"channel.range_limit": 4.0},
    ]
    for change in changes:
        write_run(tmp_path / "comm", base_config(algo="d2cbrl", seed=0, **change))
    for k in (None, 20):
        write_run(tmp_path / "memory", base_config(algo="d2cbrl", seed=0, **{"cbr.max_cases": k}))
    comm, memory = load_results(tmp_path)
    assert sorted(c.label for c in comm.conditions) == [
        "D²CBRL-DQN",  # the base: delay 0 in 4 of 5 conditions, drop 0 in 3, no range limit in 4
        "D²CBRL-DQN, channel.delay=5",
        "D²CBRL-DQN, channel.drop_prob=0.25",
        "D²CBRL-DQN, channel.drop_prob=0.5",
        "D²CBRL-DQN, channel.range_limit=4.0",
    ]
    assert sorted(c.label for c in memory.conditions) == [  # 1 of 2 is no majority
        "D²CBRL-DQN, cbr.max_cases=20",
        "D²CBRL-DQN, cbr.max_cases=None",
    ]


def test_missing_or_empty_results_folder_is_a_value_error(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="does not exist"):
        load_results(tmp_path / "nowhere")
    with pytest.raises(ValueError, match="no finished run"):
        load_results(tmp_path)
    write_run(tmp_path / "exp2", base_config(seed=0), finished=False)
    with pytest.raises(ValueError, match="1 unfinished"):
        load_results(tmp_path)


def test_a_finished_run_without_its_episode_table_is_unreadable(
    results_dir: Path, tmp_path: Path
) -> None:
    copy = tmp_path / "exp3"
    shutil.copytree(results_dir / "exp3", copy)
    first = sorted(copy.iterdir())[0]
    (first / "episodes.csv").unlink()
    exp = load_experiment(copy)
    assert exp.n_finished == 15
    assert exp.unreadable == ((first.name, f"{first / 'episodes.csv'} does not exist"),)


def test_conditions_that_share_a_key_are_ordered_by_value_with_no_cap_last(
    tmp_path: Path,
) -> None:
    """As text their configs order ``max_cases`` 100, 20, 50, null and ``delay`` 0, 20, 5;
    the report orders numbers by value and an unset cap after every number."""
    folder = tmp_path / "exp-memory"
    for max_cases in (100, None, 20, 50):
        write_run(folder, base_config(algo="d2cbrl", seed=0, **{"cbr.max_cases": max_cases}))
    for delay in (20, 0, 5):
        write_run(folder, base_config(algo="idqn", seed=0, **{"channel.delay": delay}))
    exp = load_experiment(folder)
    assert [c.label for c in exp.conditions] == [
        "IDQN, channel.delay=0",
        "IDQN, channel.delay=5",
        "IDQN, channel.delay=20",
        "D²CBRL-DQN, cbr.max_cases=20",
        "D²CBRL-DQN, cbr.max_cases=50",
        "D²CBRL-DQN, cbr.max_cases=100",
        "D²CBRL-DQN, cbr.max_cases=None",
    ]


# The config fields a condition's uid held when the committed reports were built: the uid
# seeds every bootstrap, so a field added since must stay out of it at its default.
PUBLISHED_UID_FIELDS = {
    *("agent_id", "algo", "device", "episodes", "sharing"),
    *(f"cbr.{f}" for f in ("delta_minus", "delta_plus", "delta_zero", "epsilon_d")),
    *(f"cbr.{f}" for f in ("loop_erasure", "max_cases", "retrieval_ties", "t_init")),
    "cbr.theta_min",
    *(f"channel.{f}" for f in ("case_budget", "delay", "drop_prob", "in_flight_at_end")),
    "channel.range_limit",
    *(f"dqn.{f}" for f in ("batch_size", "gamma", "learning_starts", "lr", "replay_capacity")),
    *("dqn.target_update_every", "dqn.w_cbr"),
    *(f"env.{f}" for f in ("collision", "global_coords", "grid_size", "max_steps")),
    *(f"env.{f}" for f in ("n_agents", "n_obstacles", "shift_every", "shift_schedule")),
    "env.view_size",
    *(f"exploration.{f}" for f in ("decay", "epsilon_case", "epsilon_dqn", "floor")),
}


def test_a_condition_uid_holds_the_published_fields_only(tmp_path: Path) -> None:
    """A new config field at its default leaves every uid (and CI) of the committed reports
    as it was: list it in conditions.LATER_FIELDS."""
    from d2cbrl.report.conditions import LATER_FIELDS
    from d2cbrl.results import flatten

    write_run(tmp_path / "runs", base_config(algo="d2cbrl", seed=0))
    (condition,) = load_experiment(tmp_path / "runs").conditions
    fields = set(flatten(json.loads(condition.uid)))
    assert fields == PUBLISHED_UID_FIELDS, (
        f"{sorted(fields - PUBLISHED_UID_FIELDS)} joined the condition uid: add them to "
        f"LATER_FIELDS ({LATER_FIELDS})"
    )
    changed = base_config(algo="d2cbrl", seed=0, **{"dqn.train_frequency": 4})
    write_run(tmp_path / "other", changed)
    (other,) = load_experiment(tmp_path / "other").conditions
    assert json.loads(other.uid)["dqn"]["train_frequency"] == 4  # away from its default: in it


def test_paired_gives_the_seeds_both_conditions_hold_in_order_with_their_values(
    tmp_path: Path,
) -> None:
    for seed in (2, 0, 1):
        write_run(tmp_path / "exp", base_config(algo="idqn", seed=seed))
    for seed in (3, 1, 2):
        write_run(tmp_path / "exp", base_config(algo="d2cbrl", seed=seed))
    idqn, d2 = (
        next(c for c in load_experiment(tmp_path / "exp").conditions if c.algo == algo)
        for algo in ("idqn", "d2cbrl")
    )
    seeds, x, y = paired(idqn, d2, "success_rate")
    assert seeds == [1, 2]  # seed 0 only IDQN has, seed 3 only D²CBRL-DQN
    assert x.tolist() == [idqn.per_seed("success_rate")[s] for s in (1, 2)]
    assert y.tolist() == [d2.per_seed("success_rate")[s] for s in (1, 2)]
    assert x.tolist() != y.tolist()  # the sides are not swapped
    none_seeds, none_x, none_y = paired(None, d2, "success_rate")
    assert none_seeds == [] and none_x.size == none_y.size == 0
