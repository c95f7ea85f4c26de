"""The experiment grids: docs/design.md#experiments' structure and counts, profiles, seeds,
labels."""

from __future__ import annotations

import math

import pytest

from d2cbrl.catalog import (
    PAPER_EXPERIMENTS,
    PROFILES,
    experiment_configs,
    experiment_runs,
)
from d2cbrl.config import TrainConfig
from d2cbrl.training import make_env, run_streams

# docs/design.md#experiments: axis values, seeds, and the fields every run of the experiment sets
PAPER = {
    "exp1-coords": (
        {"algo": ("idqn", "dqn_sh_cbr", "d2cbrl")},
        5,
        {"episodes": 300, "env.n_agents": 2, "env.global_coords": True},
    ),
    "exp1-nocoords": (
        {"algo": ("idqn", "dqn_sh_cbr", "d2cbrl")},
        5,
        {"episodes": 500, "env.n_agents": 2, "env.global_coords": False},
    ),
    "exp2": (
        {"algo": ("dqn_sh_cbr", "d2cbrl"), "delta_zero": (0.0, 0.3)},
        15,
        {"episodes": 500, "env.n_agents": 2, "env.global_coords": False},
    ),
    "exp3": (
        {"n_agents": (2, 4, 6, 8), "grid_size": (10, 15, 20, 25), "sharing": (True, False)},
        15,
        {"algo": "d2cbrl", "episodes": 300, "env.n_obstacles": 20, "env.global_coords": False},
    ),
}
AXIS_FIELDS = {
    "algo": "algo",
    "delta_zero": "cbr.delta_zero",
    "sharing": "sharing",
    "n_agents": "env.n_agents",
    "grid_size": "env.grid_size",
}
ARTEFACTS = {
    "exp1-coords": ("table1", "fig3a", "fig3b"),
    "exp1-nocoords": ("table2", "fig4a", "fig4b"),
    "exp2": ("fig5a", "fig5b"),
    "exp3": ("fig6",),
}


def _get(config: TrainConfig, dotted: str) -> object:
    value: object = config
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


def test_the_four_experiments_and_their_artefacts() -> None:
    assert list(PAPER_EXPERIMENTS) == ["exp1-coords", "exp1-nocoords", "exp2", "exp3"]
    assert PROFILES == ("paper", "quick", "smoke")
    for name, artefacts in ARTEFACTS.items():
        assert PAPER_EXPERIMENTS[name].artefacts == artefacts


@pytest.mark.parametrize("name", list(PAPER))
def test_paper_profile_is_design_section_4_exactly(name: str) -> None:
    axes, n_seeds, fixed = PAPER[name]
    runs = experiment_runs(name, "paper")
    n_settings = math.prod(len(v) for v in axes.values())
    assert len(runs) == n_settings * n_seeds  # exp1: 3 × 5, exp2: 4 × 15, exp3: 32 × 15
    assert {r.seed for r in runs} == set(range(n_seeds))
    seen = {(tuple(r.label.items()), r.seed) for r in runs}
    assert len(seen) == len(runs)  # every setting × seed exactly once
    defaults = TrainConfig()
    for run in runs:
        assert list(run.label) == list(axes)
        for axis, value in run.label.items():
            assert value in axes[axis]
            assert _get(run.config, AXIS_FIELDS[axis]) == value
        for dotted, value in fixed.items():
            assert _get(run.config, dotted) == value
        # Everything else is the paper's parameter set, i.e. TrainConfig's defaults.
        reset = {f: _get(defaults, f) for f in (*fixed, *(AXIS_FIELDS[a] for a in axes))}
        assert run.config.replace(seed=0, **reset) == defaults


def test_exp3_paper_is_480_runs_over_32_settings() -> None:
    runs = experiment_runs("exp3")
    assert len(runs) == 480
    assert len({tuple(r.label.values()) for r in runs}) == 32
    assert {r.config.sharing for r in runs} == {True, False}
    assert {(r.config.env.n_agents, r.config.env.grid_size) for r in runs} == {
        (n, g) for n in (2, 4, 6, 8) for g in (10, 15, 20, 25)
    }


@pytest.mark.parametrize("profile", ["quick", "smoke"])
@pytest.mark.parametrize("name", list(PAPER))
def test_smaller_profiles_keep_the_structure(name: str, profile: str) -> None:
    experiment = PAPER_EXPERIMENTS[name]
    paper, small = experiment.axis_values("paper"), experiment.axis_values(profile)
    assert list(small) == list(paper)
    for axis in paper:
        assert len(small[axis]) == len(paper[axis])
        if axis != "grid_size":  # only grid sides shrink; algorithms, N, δ⁰, sharing stay
            assert small[axis] == paper[axis]
    paper_run = experiment_runs(name, "paper")[0].config
    runs = experiment_runs(name, profile)
    assert len(runs) < len(experiment_runs(name, "paper"))
    assert {r.seed for r in runs} == set(range(len(runs) // len(experiment.settings(profile))))
    for run in runs:
        c = run.config
        assert c.episodes < paper_run.episodes
        # Same number of layouts, so the same number of shifts per run.
        assert c.episodes % c.env.shift_every == 0
        assert c.episodes // c.env.shift_every == paper_run.episodes // paper_run.env.shift_every
        assert c.env.max_steps < paper_run.env.max_steps
        # ε reaches the paper's value at the end of the first layout (just before the shift).
        assert c.exploration.decay**c.env.shift_every == pytest.approx(0.95**100)
        assert c.env.global_coords == paper_run.env.global_coords
        assert c.env.grid_size < 30
    if profile == "smoke":
        assert len(runs) == len(experiment.settings("smoke"))  # one seed
        assert all(r.config.env.view_size == 5 and r.config.episodes <= 10 for r in runs)


@pytest.mark.parametrize("name", ["exp1-coords", "exp2"])
def test_quick_keeps_the_paper_obstacle_density(name: str) -> None:
    env = experiment_runs(name, "quick")[0].config.env
    assert env.n_obstacles / env.grid_size**2 == pytest.approx(20 / 30**2, rel=0.15)


def test_quick_exp3_scales_every_grid_side_and_the_obstacles_alike() -> None:
    sides = PAPER_EXPERIMENTS["exp3"].axis_values("quick")["grid_size"]
    ratios = [q / p for q, p in zip(sides, (10, 15, 20, 25), strict=True)]
    assert ratios == pytest.approx([ratios[0]] * 4)
    env = experiment_runs("exp3", "quick")[0].config.env
    assert env.n_obstacles == pytest.approx(20 * ratios[0] ** 2, abs=0.5)


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("name", list(PAPER))
def test_run_ids_are_unique_within_an_experiment(name: str, profile: str) -> None:
    ids = [run.run_id for run in experiment_runs(name, profile)]
    assert len(set(ids)) == len(ids)


@pytest.mark.parametrize("name", list(PAPER))
def test_runs_are_seed_major_and_deterministic(name: str) -> None:
    runs = experiment_runs(name, "quick")
    assert [r.seed for r in runs] == sorted(r.seed for r in runs)
    again = experiment_runs(name, "quick")
    assert [r.run_id for r in runs] == [r.run_id for r in again]
    assert experiment_configs(name, "quick") == [r.config for r in runs]


def test_one_seed_pairs_every_setting_on_the_same_layouts() -> None:
    runs = experiment_runs("exp1-nocoords", "smoke", seeds=[0, 1])
    starts: dict[int, set[bytes]] = {}
    for run in runs:
        env_seed, _ = run_streams(run.seed)
        env = make_env(run.config)
        observations, _ = env.reset(seed=env_seed, options={"episode": 2})  # layout 1
        views = b"".join(observations[a]["view"].tobytes() for a in env.possible_agents)
        starts.setdefault(run.seed, set()).add(views)
    assert all(len(layouts) == 1 for layouts in starts.values())  # idqn, dqn_sh_cbr, d2cbrl
    assert starts[0] != starts[1]  # and another seed meets other layouts


def test_explicit_seeds_replace_the_profiles() -> None:
    runs = experiment_runs("exp2", "smoke", seeds=[7, 3])
    assert [r.seed for r in runs] == [7, 7, 7, 7, 3, 3, 3, 3]
    run = runs[0]
    assert run.run_id == run.config.run_id() and run.experiment == "exp2"
    assert run.profile == "smoke"
    assert run.setting == "algo=dqn_sh_cbr delta_zero=0.0"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"name": "exp4"}, "exp1-coords, exp1-nocoords, exp2, exp3"),
        ({"name": "exp1-coords", "profile": "fast"}, "paper, quick, smoke"),
        ({"name": "exp1-coords", "seeds": []}, "seeds"),
        ({"name": "exp1-coords", "seeds": [0, 0]}, "distinct"),
        ({"name": "exp1-coords", "seeds": [-1]}, "seeds"),
        ({"name": "exp1-coords", "seeds": [1.5]}, "seeds"),
        ({"name": "exp1-coords", "seeds": [True]}, "seeds"),
    ],
)
def test_bad_names_profiles_and_seeds_are_value_errors(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        experiment_configs(**kwargs)


def test_the_readings_studies_are_experiment_1_with_more_axes() -> None:
    from d2cbrl.catalog import ALL_EXPERIMENTS, STUDIES

    assert list(STUDIES)[:3] == ["readings-coords", "readings-nocoords", "readings-nocoords-cbr"]
    assert list(ALL_EXPERIMENTS) == [*PAPER_EXPERIMENTS, *STUDIES]
    for profile in PROFILES:
        coords = experiment_runs("readings-coords", profile)
        nocoords = [
            *experiment_runs("readings-nocoords", profile),
            *experiment_runs("readings-nocoords-cbr", profile),
        ]
        for runs, base, n_settings in [
            (coords, "exp1-coords", 3 * 2),
            (nocoords, "exp1-nocoords", 2 + 2 * 2 * 3),
        ]:
            assert len(runs) == n_settings * PAPER_EXPERIMENTS[base].scale(profile).seeds
            # The default readings (stay, ε_d = 1.5) are Experiment 1's own runs: same ids.
            default = {
                r.run_id
                for r in runs
                if r.label["collision"] == "stay" and r.label.get("epsilon_d", 1.5) == 1.5
            }
            assert default == {r.run_id for r in experiment_runs(base, profile)}
    labels = {tuple(r.label.values()) for r in experiment_runs("readings-nocoords-cbr", "quick")}
    assert ("d2cbrl", "terminate", 0.5) in labels
    assert all(r.config.algo == "idqn" for r in experiment_runs("readings-nocoords", "quick"))


# ---------------------------------------------------------------- the studies beyond the paper

ISSUE10 = {"exp-comm": 21, "exp-memory": 12, "exp-scale": 12, "exp-shifts": 12}  # settings


def _flat(config: TrainConfig) -> dict[str, object]:
    from d2cbrl.config import leaf_fields

    return {name: _get(config, name) for name, _ in leaf_fields()}


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("name", list(ISSUE10))
def test_issue10_studies_are_experiment_1_nocoords_with_their_axes(name: str, profile: str) -> None:
    from d2cbrl.catalog import STUDIES

    experiment = STUDIES[name]
    runs = experiment_runs(name, profile)
    base = PAPER_EXPERIMENTS["exp1-nocoords"].scale(profile)
    assert len(experiment.settings(profile)) == ISSUE10[name]
    assert len(runs) == ISSUE10[name] * base.seeds
    assert len({r.run_id for r in runs}) == len(runs)
    for run in runs:  # the profile's size, as Experiment 1 without coordinates
        assert run.config.episodes == base.overrides["episodes"]
        assert not run.config.env.global_coords
    # The paper's default setting of each study is Experiment 1's own run (one id, one folder).
    seeds = {r.seed for r in runs}  # exp1 may have more seeds (quick: three)
    exp1 = {r.run_id for r in experiment_runs("exp1-nocoords", profile) if r.seed in seeds}
    assert len(exp1 & {r.run_id for r in runs}) == {"exp-memory": 2}.get(name, 3) * base.seeds


@pytest.mark.parametrize("profile", PROFILES)
def test_exp_comm_sweeps_one_fault_at_a_time_from_the_perfect_channel(profile: str) -> None:
    runs = {r.label["channel"]: r.config for r in experiment_runs("exp-comm", profile, seeds=[0])}
    perfect = {
        "": _flat(runs.pop("perfect")),
        "shared_replay ": _flat(runs.pop("shared_replay perfect")),
    }
    assert perfect["shared_replay "] == {**perfect[""], "algo": "shared_replay"}
    assert _flat(runs.pop("no sharing")) == {**perfect[""], "sharing": False}
    assert _flat(runs.pop("dqn_sh_cbr")) == {**perfect[""], "algo": "dqn_sh_cbr"}
    assert _flat(runs.pop("idqn")) == {**perfect[""], "algo": "idqn"}
    grid = perfect[""]["env.grid_size"]
    for learner, reference in perfect.items():
        faults: dict[str, list[object]] = {}
        for label, config in runs.items():
            if not label.startswith(learner) or (not learner and label.startswith("shared")):
                continue
            differ = {k: v for k, v in _flat(config).items() if reference[k] != v}
            assert len(differ) == 1, label  # exactly one fault
            ((field, value),) = differ.items()
            assert label.removeprefix(learner).startswith(field.removeprefix("channel."))
            faults.setdefault(field, []).append(value)
        assert faults["channel.drop_prob"] == [0.25, 0.5, 0.75, 1.0]
        assert faults["channel.delay"] == [5, 20]
        assert faults["channel.range_limit"] == [float(round(grid / 3))]  # a third of the side
        assert faults["channel.case_budget"] == [round(grid / 3)]
    assert len(runs) == 16


def test_exp_memory_exp_scale_exp_shifts_axes() -> None:
    memory = experiment_runs("exp-memory", "paper", seeds=[0])
    assert [(r.config.algo, r.config.cbr.max_cases, r.config.cbr.delta_zero) for r in memory] == [
        (algo, k, d)
        for algo in ("dqn_sh_cbr", "d2cbrl")
        for k, d in ((None, 0.1), (100, 0.1), (50, 0.1), (20, 0.1), (None, 0.0), (None, 0.3))
    ]
    assert [r.label["memory"] for r in memory[:6]] == [
        "K=∞",
        "K=100",
        "K=50",
        "K=20",
        "δ⁰=0",
        "δ⁰=0.3",
    ]
    smoke = {r.config.cbr.max_cases for r in experiment_runs("exp-memory", "smoke")}
    assert smoke == {None, 20, 10, 5}
    # Beside the caps, Experiment 2's decay rule: its very runs (one id, one folder), per profile.
    for profile in PROFILES:
        decay = {
            r.run_id for r in experiment_runs("exp-memory", profile) if "δ⁰" in r.label["memory"]
        }
        seeds = range(PAPER_EXPERIMENTS["exp1-nocoords"].scale(profile).seeds)
        assert decay == {r.run_id for r in experiment_runs("exp2", profile, seeds=list(seeds))}
    scale = experiment_runs("exp-scale", "quick", seeds=[0])
    assert {(r.config.algo, r.config.env.n_agents) for r in scale} == {
        (a, n) for a in ("idqn", "dqn_sh_cbr", "d2cbrl") for n in (2, 3, 4, 5)
    }
    shifts = experiment_runs("exp-shifts", "quick", seeds=[0])
    assert [r.label["shift_schedule"] for r in shifts[:4]] == [
        "full_resample", "target_only", "obstacles_only", "drift_obstacles"
    ]  # fmt: skip
    assert all(make_env(r.config).shift_schedule is not None for r in shifts)


@pytest.mark.parametrize("profile", PROFILES)
def test_exp_sharing_is_six_learners_by_coords_by_team_size(profile: str) -> None:
    runs = experiment_runs("exp-sharing", profile)
    n_seeds = {"paper": 5, "quick": 2, "smoke": 1}[profile]
    assert len(runs) == 6 * 2 * 2 * n_seeds
    learners = {
        (r.config.algo, r.config.sharing, r.config.env.global_coords, r.config.env.n_agents)
        for r in runs
    }
    assert learners == {
        (algo, sharing, coords, n)
        for algo, sharing in [
            ("idqn", True),
            ("param_sharing", True),
            ("shared_replay", True),
            ("dqn_sh_cbr", True),
            ("d2cbrl", True),
            ("d2cbrl", False),
        ]
        for coords in (True, False)
        for n in (2, 4)
    }
    assert len({r.run_id for r in runs}) == len(runs)
    assert all(not r.config.agent_id for r in runs)
    # Experiment 1 without coordinates' profile, N set by the axis.
    base = experiment_runs("exp1-nocoords", profile)[0].config
    for run in runs:
        c = run.config
        assert (c.episodes, c.env.shift_every, c.env.grid_size, c.env.max_steps) == (
            base.episodes,
            base.env.shift_every,
            base.env.grid_size,
            base.env.max_steps,
        )
        assert c.exploration == base.exploration and c.dqn == base.dqn
    # The paper's setting of each learner is the run of exp1 (N = 2, same coordinates).
    seeds = {r.seed for r in runs}  # exp1 may have more seeds (quick: three)
    exp1 = {r.run_id for r in experiment_runs("exp1-nocoords", profile) if r.seed in seeds}
    same = {
        r.run_id
        for r in runs
        if r.label["n_agents"] == 2
        and not r.label["global_coords"]
        and r.label["learner"] in ("idqn", "dqn_sh_cbr", "d2cbrl")
    }
    assert same == exp1


def test_variants_set_every_field_of_their_bundle() -> None:
    from d2cbrl.catalog import Axis, Variant, Variants

    axis = Variants("learner", (Variant("a", {"algo": "idqn"}), Variant("b", {"sharing": 0})))
    assert axis.fields == ("algo", "sharing")
    assert axis.changes(axis.values[1]) == {"sharing": 0}
    assert axis.label_of(axis.values[1]) == "b"
    assert Axis("n", "env.n_agents", (2,)).changes(2) == {"env.n_agents": 2}
    assert Axis("n", "env.n_agents", (2,)).fields == ("env.n_agents",)


@pytest.mark.parametrize("profile", PROFILES)
def test_exp3_starts_each_cells_two_runs_together(profile: str) -> None:
    # The sweep starts a seed's runs longest first (stable: ties in grid order); with sharing
    # the innermost axis, each (N, G) cell's on/off runs are neighbours in that start order,
    # so a sweep stopped part-way leaves whole cells for Fig. 6's paired comparison.
    from d2cbrl.experiments.sweep import _cost

    runs = sorted(experiment_runs("exp3", profile), key=lambda r: (r.seed, -_cost(r)))
    for on, off in zip(runs[::2], runs[1::2], strict=True):
        assert (on.seed, on.config.env.n_agents, on.config.env.grid_size) == (
            off.seed,
            off.config.env.n_agents,
            off.config.env.grid_size,
        )
        assert (on.config.sharing, off.config.sharing) == (True, False)
