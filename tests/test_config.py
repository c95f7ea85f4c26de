"""The config tree: defaults, validation messages, serialisation, run ids."""

import json
from pathlib import Path

import pytest

from d2cbrl.config import TrainConfig, leaf_fields


def test_defaults_are_the_papers() -> None:
    c = TrainConfig()
    assert (c.env.grid_size, c.env.n_agents, c.env.view_size, c.env.n_obstacles) == (30, 2, 9, 20)
    assert (c.env.shift_every, c.env.max_steps, c.env.global_coords) == (100, 500, False)
    assert (c.dqn.lr, c.dqn.gamma, c.dqn.batch_size, c.dqn.replay_capacity) == (
        1e-3,
        0.9,
        32,
        20_000,
    )
    assert (c.dqn.learning_starts, c.dqn.target_update_every, c.dqn.w_cbr) == (500, 500, 2.0)
    e = c.exploration
    assert (e.epsilon_case, e.epsilon_dqn, e.decay, e.floor) == (0.9, 0.9, 0.95, 0.01)
    b = c.cbr
    assert (b.t_init, b.delta_plus, b.delta_minus, b.delta_zero, b.theta_min, b.epsilon_d) == (
        0.5,
        0.1,
        0.1,
        0.1,
        0.1,
        1.5,
    )
    assert (c.channel.drop_prob, c.channel.delay, c.channel.range_limit, c.channel.case_budget) == (
        0.0,
        0,
        None,
        None,
    )


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"episodes": 0}, "episodes"),
        ({"seed": -1}, "seed"),
        ({"algo": "ppo"}, "algo"),
        ({"env.view_size": 8}, "view_size"),
        ({"env.n_agents": 0}, "n_agents"),
        ({"env.n_obstacles": 10_000}, "obstacle"),
        ({"dqn.lr": 0.0}, "dqn.lr"),
        ({"dqn.gamma": 1.5}, "dqn.gamma"),
        ({"dqn.batch_size": 2.5}, "dqn.batch_size"),
        ({"dqn.learning_starts": 30_000}, "dqn.learning_starts"),
        ({"exploration.decay": 0.0}, "exploration.decay"),
        ({"cbr.delta_zero": -0.1}, "cbr.delta_zero"),
        ({"cbr.epsilon_d": 0}, "cbr.epsilon_d"),
        ({"channel.drop_prob": 2.0}, "channel.drop_prob"),
        ({"channel.case_budget": 0}, "channel.case_budget"),
        ({"env.global_coords": 1}, "env.global_coords"),
        ({"dqn.nope": 1}, "dqn.nope"),
        ({"algo": "idqn", "sharing": False}, "sharing"),
    ],
)
def test_bad_values_name_the_field(changes: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        TrainConfig().replace(**changes)


def test_round_trip_and_run_id() -> None:
    c = TrainConfig().replace(**{"algo": "dqn_sh_cbr", "env.grid_size": 12, "cbr.delta_zero": 0.3})
    again = TrainConfig.from_dict(json.loads(json.dumps(c.to_dict())))
    assert again == c
    assert again.run_id() == c.run_id()
    assert len(c.run_id()) == 12
    assert c.run_id() != TrainConfig().run_id()
    assert c.replace(seed=1).run_id() != c.run_id()


def test_int_given_for_float_is_canonical() -> None:
    """`--lr 1` and `--lr 1.0` are the same experiment and must hash alike."""
    assert TrainConfig().replace(**{"cbr.epsilon_d": 2}).run_id() == (
        TrainConfig().replace(**{"cbr.epsilon_d": 2.0}).run_id()
    )


def test_from_dict_rejects_unknown_keys() -> None:
    with pytest.raises(ValueError, match=r"env\.gridsize"):
        TrainConfig.from_dict({"env": {"gridsize": 3}})
    with pytest.raises(ValueError, match="mapping"):
        TrainConfig.from_dict({"env": 3})


def test_every_leaf_has_a_unique_flag() -> None:
    flags = [f.metadata["flag"] for _, f in leaf_fields()]
    assert len(flags) == len(set(flags))
    assert {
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
    } <= set(flags)


def test_device_enters_the_run_id_unless_it_is_the_cpu() -> None:
    """A cuda run is another result than a cpu run; cpu runs keep the ids they had before the
    field existed (this hash was computed by the code without ``device``)."""
    default = TrainConfig()
    assert default.device == "cpu" and default.to_dict()["device"] == "cpu"  # in config.json
    assert default.run_id() == "f5ef68ee9763"
    cuda = default.replace(device="cuda")
    assert cuda.run_id() != default.run_id()
    assert TrainConfig.from_dict(json.loads(json.dumps(cuda.to_dict()))) == cuda
    old = default.to_dict()
    del old["device"]  # a config.json written before the field existed
    assert TrainConfig.from_dict(old).run_id() == default.run_id()
    with pytest.raises(ValueError, match="device must be one of cpu, cuda, got 'auto'"):
        default.replace(device="auto")  # a request for the CLI to resolve, not an identity


def test_stored_cpu_runs_keep_their_folder_names() -> None:
    configs = sorted(Path(__file__).parents[1].glob("results/*/*/*/config.json"))
    assert configs, "the repository's results/ holds run folders"
    for path in configs:
        stored = json.loads(path.read_text())
        config = TrainConfig.from_dict(stored["config"])
        assert config.device == "cpu"
        assert config.run_id() == stored["run_id"] == path.parent.name


def test_agent_id_is_param_sharing_only_and_enters_the_run_id_only_when_on() -> None:
    shared = TrainConfig(algo="param_sharing")
    assert "agent_id" in shared.to_dict()  # in config.json
    with_id = shared.replace(agent_id=True)
    assert with_id.run_id() != shared.run_id()
    old = TrainConfig().to_dict()
    del old["agent_id"]  # a config.json written before the field existed
    assert TrainConfig.from_dict(old).run_id() == TrainConfig().run_id() == "f5ef68ee9763"
    with pytest.raises(ValueError, match=r"agent_id=True \(--agent-id\) applies to param_sharing"):
        TrainConfig(algo="d2cbrl", agent_id=True)
