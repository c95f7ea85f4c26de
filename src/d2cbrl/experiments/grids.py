"""The paper's experiments (Section VI) as data.

An :class:`Experiment` declares a grid — its :class:`Axis` values — and, per profile, the
config overrides and the number of seeds, all written out as literals in
:data:`PAPER_EXPERIMENTS` (``d2cbrl sweep EXP --list --profile P`` prints them and every run).
:func:`experiment_runs` expands one into a :class:`RunSpec` per setting × seed (BenchMARL
style), in a fixed order: seed-major, then the axes' product in declaration order.

==================  =====================================================  ===================
experiment          grid (paper profile)                                   paper artefacts
==================  =====================================================  ===================
``exp1-coords``     algo ∈ {idqn, dqn_sh_cbr, d2cbrl}; N=2, coords, 300 ep  table1, fig3a, fig3b
                    × 5 seeds = 15 runs
``exp1-nocoords``   same, no coords, 500 episodes; × 5 seeds = 15 runs      table2, fig4a, fig4b
``exp2``            algo ∈ {dqn_sh_cbr, d2cbrl} × δ⁰ ∈ {0, 0.3}; 500 ep     fig5a, fig5b
                    × 15 seeds = 60 runs
``exp3``            N ∈ {2,4,6,8} × G ∈ {10,…,25} × sharing ∈ {on, off};    fig6
                    300 ep × 15 seeds = 480 runs
==================  =====================================================  ===================

Studies beyond the paper (:data:`STUDIES`): the ``readings-*`` grids, and
``exp-sharing``: learner ∈ {idqn, param_sharing, shared_replay, dqn_sh_cbr, d2cbrl,
d2cbrl_no_sharing} × coords ∈ {on, off} × N ∈ {2, 4}; 500 episodes × 5 seeds = 120 runs.

Profiles shrink an experiment without changing its structure (same algorithms, same axes,
same number of layouts and so of shifts per run):

- ``paper``: docs/design.md#experiments exactly (the defaults of
  :class:`~d2cbrl.config.TrainConfig` are the paper's Section VI-A parameters).
- ``quick``: minutes on a laptop. Two seeds (three for Experiment 1, whose claims need three),
  fewer episodes, a smaller grid with the paper's obstacle density, a shorter horizon;
  ``shift_every`` shrinks with the episodes, and the ε decay is raised to the power paper-
  episodes-per-layout / quick-episodes-per-layout, so that ε reaches its floor at the same
  point of the first layout as in the paper (just before the first shift) — after a shift,
  every learner must adapt without fresh random exploration, as in the paper (timings:
  docs/results/quick-profile.md).
- ``smoke``: seconds, for tests: an 8×8-ish grid, a 5×5 view, a few episodes, one seed, a tiny
  replay.

Beyond the paper, :data:`STUDIES`: ``readings-*``, and

==================  =====================================================  ===================
study               grid (paper profile; all without coordinates)          report section
==================  =====================================================  ===================
``exp-comm``        D²CBRL-DQN and shared replay under each channel fault   success, reward,
                    alone (drop, delay, range, budget: one-factor sweeps    recovery vs fault
                    from the perfect channel) + no sharing, IDQN and
                    DQN_Sh(CBR); 500 ep × 5 seeds = 100 runs
``exp-memory``      {dqn_sh_cbr, d2cbrl} × (max_cases ∈ {∞, 100, 50, 20}     cases, bytes vs
                    + δ⁰ ∈ {0, 0.3} unbounded); 500 ep × 5 seeds = 60 runs  success, reward
``exp-scale``       the three learners × N ∈ {2, 3, 4, 5}; 60 runs           generic
``exp-shifts``      the three learners × the four shift schedules; 60 runs  generic
==================  =====================================================  ===================

A one-factor sweep is a :class:`Variants` axis: named settings, each a bundle of overrides,
where the axes' product would hold settings nobody asked for (every fault at once, or a
"no sharing" DQN_Sh(CBR)).

Seeds are ``0 … k−1``; the environment's layouts derive from the run seed alone
(:func:`d2cbrl.training.run_streams`), so all settings run with one seed meet the same layouts
(paired comparisons).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from d2cbrl.config import SHIFT_SCHEDULES, TrainConfig

__all__ = [
    "ALL_EXPERIMENTS",
    "PAPER_EXPERIMENTS",
    "PROFILES",
    "STUDIES",
    "Axis",
    "Experiment",
    "RunSpec",
    "Scale",
    "Variant",
    "Variants",
    "experiment_configs",
    "experiment_runs",
    "get_experiment",
]

PROFILES = ("paper", "quick", "smoke")


@dataclass(frozen=True)
class Axis:
    """One dimension of an experiment grid.

    ``name`` is the key in each run's label (what the report groups and plots by), ``field``
    the dotted :class:`~d2cbrl.config.TrainConfig` field it sets, ``values`` its paper values.
    (A dimension whose values set several fields at once is a :class:`Variants`.)
    """

    name: str
    field: str
    values: tuple[Any, ...]

    @property
    def fields(self) -> tuple[str, ...]:
        """The dotted config fields the axis sets: its one field."""
        return (self.field,)

    def label_of(self, value: Any) -> Any:
        """What a run's label holds for ``value``: the value itself."""
        return value

    def changes(self, value: Any) -> dict[str, Any]:
        """The config overrides of ``value``: its one field."""
        return {self.field: value}


@dataclass(frozen=True)
class Variant:
    """One named setting of a :class:`Variants` axis: config overrides (dotted field → value)."""

    name: str
    overrides: Mapping[str, Any]


@dataclass(frozen=True)
class Variants:
    """A dimension of named settings, each its own bundle of overrides (one-factor sweeps and
    reference settings beside them). A run's label holds the variant's ``name``."""

    name: str
    values: tuple[Variant, ...]

    @property
    def fields(self) -> tuple[str, ...]:
        """Every dotted config field some variant sets, in order of first appearance."""
        return tuple(dict.fromkeys(f for v in self.values for f in v.overrides))

    def label_of(self, value: Variant) -> str:
        """The variant's name."""
        return value.name

    def changes(self, value: Variant) -> dict[str, Any]:
        """The variant's overrides."""
        return dict(value.overrides)


@dataclass(frozen=True)
class Scale:
    """The size of one profile of an experiment: its seeds and config overrides.

    ``overrides`` (dotted field → value) apply to every run, before the axes. ``axis_values``
    replaces the paper values of an axis (by axis name) where a profile must shrink the axis
    itself, e.g. Experiment 3's grid sizes; the axis and its number of values stay the same.
    """

    seeds: int
    overrides: Mapping[str, Any]
    axis_values: Mapping[str, tuple[Any, ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class RunSpec:
    """One training run of an experiment: a setting (its ``label``) with one seed.

    ``label`` maps each axis name to its value in this run (the seed is not part of it), so
    the runs of one setting — one line of a table, one curve — share a label. Treat it as
    read-only.
    """

    experiment: str
    profile: str
    label: dict[str, Any]
    config: TrainConfig

    @property
    def seed(self) -> int:
        """The run seed (``config.seed``)."""
        return self.config.seed

    @property
    def run_id(self) -> str:
        """The run folder's name: the hash of the config."""
        return self.config.run_id()

    @property
    def setting(self) -> str:
        """The label as text, e.g. ``"algo=d2cbrl delta_zero=0.3"``."""
        return " ".join(f"{key}={value}" for key, value in self.label.items())


@dataclass(frozen=True)
class Experiment:
    """One experiment of the paper: a grid of settings, each run with several seeds."""

    name: str
    description: str
    artefacts: tuple[str, ...]  # the paper's tables / figures it reproduces ("table1", "fig3a")
    axes: tuple[Axis | Variants, ...]
    profiles: Mapping[str, Scale]

    def axis_values(self, profile: str) -> dict[str, tuple[Any, ...]]:
        """Each axis's values under ``profile`` (axis name → values)."""
        scale = self.scale(profile)
        return {axis.name: scale.axis_values.get(axis.name, axis.values) for axis in self.axes}

    def scale(self, profile: str) -> Scale:
        """The :class:`Scale` of ``profile``; ValueError naming the valid ones otherwise."""
        _check_profile(profile)
        return self.profiles[profile]

    def settings(self, profile: str = "paper") -> list[dict[str, Any]]:
        """The grid's settings as labels (axis name → value), the axes' product in order."""
        return [label for label, _ in self._grid(profile)]

    def _grid(self, profile: str) -> list[tuple[dict[str, Any], dict[str, Any]]]:
        """(label, config overrides) of every setting, the axes' product in order."""
        values = self.axis_values(profile)
        per_axis = [
            [(axis.name, axis.label_of(v), axis.changes(v)) for v in values[axis.name]]
            for axis in self.axes
        ]
        grid = []
        for combo in itertools.product(*per_axis):
            label = {name: value for name, value, _ in combo}
            changes = {f: v for _, _, overrides in combo for f, v in overrides.items()}
            grid.append((label, changes))
        return grid

    def n_runs(self, profile: str = "paper") -> int:
        """Settings × seeds under ``profile``."""
        return len(self.settings(profile)) * self.scale(profile).seeds

    def runs(self, profile: str = "paper", seeds: Sequence[int] | None = None) -> list[RunSpec]:
        """Every run, seed-major: all settings of seed 0, then of seed 1, …

        ``seeds`` replaces the profile's ``0 … k−1``.
        """
        scale = self.scale(profile)
        seed_list = list(range(scale.seeds)) if seeds is None else _checked_seeds(seeds)
        base = TrainConfig().replace(**scale.overrides)
        grid = self._grid(profile)
        out: list[RunSpec] = []
        for seed in seed_list:
            for label, changes in grid:
                config = base.replace(seed=seed, **changes)
                out.append(RunSpec(self.name, profile, dict(label), config))
        return out


def _check_profile(profile: str) -> None:
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; choose one of: {', '.join(PROFILES)}")


def _checked_seeds(seeds: Sequence[int]) -> list[int]:
    values = list(seeds)
    if not values:
        raise ValueError("seeds must not be empty")
    for seed in values:
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
            raise ValueError(f"seeds must be integers in [0, 2**63), got {seed!r}")
    if len(set(values)) != len(values):
        raise ValueError(f"seeds must be distinct, got {values}")
    return values


# -- the experiments, every profile spelled out ------------------------------------------------
#
# Read a profile as: `d2cbrl sweep EXP --profile P` runs `seeds` seeds (0 … k−1) of
# `TrainConfig()` with these overrides, over the experiment's axes (with `axis_values` where a
# profile shrinks an axis). The quick and smoke rows follow the module docstring's rules, which
# tests/experiments/test_grids.py checks on every row: the paper's number of layouts
# (`episodes` / `env.shift_every`), ε decay 0.95 ** (100 / episodes per layout), a shorter
# horizon, the paper's obstacle density.

# The smoke profile's tiny network workload: a 5×5 view and a small replay.
_SMOKE_NETWORK = {
    "env.view_size": 5,
    "dqn.batch_size": 8,
    "dqn.replay_capacity": 500,
    "dqn.learning_starts": 16,
    "dqn.target_update_every": 20,
}

# Experiments 1–2 quick: G = 15 (half the paper's 30) with 5 obstacles (20 × ¼, the paper's
# density), 30 episodes per layout, a 150-step horizon. Smoke: G = 8, 2 episodes per layout.
_QUICK_EXP12 = {
    "episodes": 150,
    "env.shift_every": 30,
    "env.grid_size": 15,
    "env.n_obstacles": 5,
    "env.max_steps": 150,
    "exploration.decay": 0.95 ** (100 / 30),
}
_SMOKE_EXP12 = {
    "episodes": 10,
    "env.shift_every": 2,
    "env.grid_size": 8,
    "env.n_obstacles": 4,
    "env.max_steps": 30,
    "exploration.decay": 0.95 ** (100 / 2),
    **_SMOKE_NETWORK,
}

_ALGOS = Axis("algo", "algo", ("idqn", "dqn_sh_cbr", "d2cbrl"))

PAPER_EXPERIMENTS: dict[str, Experiment] = {
    "exp1-coords": Experiment(
        name="exp1-coords",
        description="IDQN vs DQN_Sh(CBR) vs D²CBRL-DQN, 2 agents, with global coordinates, "
        "300 episodes",
        artefacts=("table1", "fig3a", "fig3b"),
        axes=(_ALGOS,),
        profiles={
            "paper": Scale(5, {"episodes": 300, "env.n_agents": 2, "env.global_coords": True}),
            "quick": Scale(
                3,  # three seeds: the claims of Tables I–II need ≥ 3 for a verdict
                {
                    **_QUICK_EXP12,
                    "episodes": 90,
                    "env.n_agents": 2,
                    "env.global_coords": True,
                },
            ),
            "smoke": Scale(
                1,
                {
                    **_SMOKE_EXP12,
                    "episodes": 6,
                    "env.n_agents": 2,
                    "env.global_coords": True,
                },
            ),
        },
    ),
    "exp1-nocoords": Experiment(
        name="exp1-nocoords",
        description="IDQN vs DQN_Sh(CBR) vs D²CBRL-DQN, 2 agents, without global coordinates, "
        "500 episodes",
        artefacts=("table2", "fig4a", "fig4b"),
        axes=(_ALGOS,),
        profiles={
            "paper": Scale(5, {"episodes": 500, "env.n_agents": 2, "env.global_coords": False}),
            "quick": Scale(
                3,  # as exp1-coords
                {
                    **_QUICK_EXP12,
                    "env.n_agents": 2,
                    "env.global_coords": False,
                },
            ),
            "smoke": Scale(
                1,
                {
                    **_SMOKE_EXP12,
                    "env.n_agents": 2,
                    "env.global_coords": False,
                },
            ),
        },
    ),
    "exp2": Experiment(
        name="exp2",
        description="the decay rule: δ⁰ ∈ {0, 0.3} for DQN_Sh(CBR) and D²CBRL-DQN, 2 agents, "
        "no coordinates, 500 episodes",
        artefacts=("fig5a", "fig5b"),
        axes=(
            Axis("algo", "algo", ("dqn_sh_cbr", "d2cbrl")),
            Axis("delta_zero", "cbr.delta_zero", (0.0, 0.3)),
        ),
        profiles={
            "paper": Scale(15, {"episodes": 500, "env.n_agents": 2, "env.global_coords": False}),
            "quick": Scale(
                2,
                {
                    **_QUICK_EXP12,
                    "env.n_agents": 2,
                    "env.global_coords": False,
                },
            ),
            "smoke": Scale(
                1,
                {
                    **_SMOKE_EXP12,
                    "env.n_agents": 2,
                    "env.global_coords": False,
                },
            ),
        },
    ),
    "exp3": Experiment(
        name="exp3",
        description="D²CBRL-DQN with vs without case sharing over team size N × grid side G, "
        "no coordinates, 20 obstacles, 300 episodes",
        artefacts=("fig6",),
        # sharing innermost: each (N, G) cell's two runs are adjacent, and so start together
        # (the sweep starts a seed's runs longest first, ties in this order), so a sweep
        # stopped part-way leaves whole cells — Fig. 6 compares within a cell
        axes=(
            Axis("n_agents", "env.n_agents", (2, 4, 6, 8)),
            Axis("grid_size", "env.grid_size", (10, 15, 20, 25)),
            Axis("sharing", "sharing", (True, False)),
        ),
        profiles={
            "paper": Scale(
                15,
                {
                    "algo": "d2cbrl",
                    "episodes": 300,
                    "env.n_obstacles": 20,
                    "env.global_coords": False,
                },
            ),
            # G × 0.6 keeps the paper's ratios 2 : 3 : 4 : 5; obstacles 20 × 0.6² ≈ 7 keep the
            # density of each paired setting. Shorter layouts (15 episodes) and horizon (50
            # steps) than Exp. 1–2, since this grid has 32 settings with up to 8 agents; DQN
            # updates start after 100 transitions, so that they start within the first
            # episodes even on the 6×6 grid, as they do on the paper's grids.
            "quick": Scale(
                2,
                {
                    "algo": "d2cbrl",
                    "episodes": 45,
                    "env.shift_every": 15,
                    "env.n_obstacles": 7,
                    "env.max_steps": 50,
                    "exploration.decay": 0.95 ** (100 / 15),
                    "dqn.learning_starts": 100,
                    "env.global_coords": False,
                },
                axis_values={"grid_size": (6, 9, 12, 15)},
            ),
            "smoke": Scale(
                1,
                {
                    "algo": "d2cbrl",
                    "episodes": 6,
                    "env.shift_every": 2,
                    "env.n_obstacles": 3,
                    "env.max_steps": 30,
                    "exploration.decay": 0.95 ** (100 / 2),
                    **_SMOKE_NETWORK,
                    "env.global_coords": False,
                },
                axis_values={"grid_size": (5, 6, 7, 8)},
            ),
        },
    ),
}

# The readings of the paper the comparison hinges on (docs/design.md#collisions,
# docs/design.md#retrieval): Experiment 1 again, with the
# collision rule and (without coordinates, for the case-based learners, the only ones it
# touches) the retrieval radius ε_d as axes. Same profiles as Experiment 1; (collision=stay,
# ε_d=1.5) is Experiment 1 itself.
_COLLISION = Axis("collision", "env.collision", ("stay", "terminate"))
STUDIES: dict[str, Experiment] = {}
STUDIES["readings-coords"] = Experiment(
    name="readings-coords",
    description="Experiment 1 with coordinates under both collision rules (stay, terminate)",
    artefacts=(),
    axes=(_ALGOS, _COLLISION),
    profiles=PAPER_EXPERIMENTS["exp1-coords"].profiles,
)
STUDIES["readings-nocoords"] = Experiment(
    name="readings-nocoords",
    description="Experiment 1 without coordinates: IDQN under both collision rules (ε_d "
    "does not touch it)",
    artefacts=(),
    axes=(Axis("algo", "algo", ("idqn",)), _COLLISION),
    profiles=PAPER_EXPERIMENTS["exp1-nocoords"].profiles,
)
STUDIES["readings-nocoords-cbr"] = Experiment(
    name="readings-nocoords-cbr",
    description="Experiment 1 without coordinates: the two case-based learners under both "
    "collision rules and ε_d ∈ {0.5 (exact match), 1.5, 2.5}",
    artefacts=(),
    axes=(
        Axis("algo", "algo", ("dqn_sh_cbr", "d2cbrl")),
        _COLLISION,
        Axis("epsilon_d", "cbr.epsilon_d", (0.5, 1.5, 2.5)),
    ),
    profiles=PAPER_EXPERIMENTS["exp1-nocoords"].profiles,
)


# -- beyond the paper: unreliable radios, bounded memories, bigger teams, other shifts ---------
#
# All on Experiment 1's no-coordinates profiles (the paper's harder setting, and Experiment 2's).

_NOCOORDS = PAPER_EXPERIMENTS["exp1-nocoords"].profiles


def _comm_variants(radius: float, budget: int) -> tuple[Variant, ...]:
    """Each fault of the channel alone, from the perfect channel, for D²CBRL-DQN (cases) and
    shared replay (transitions; the budget then counts transitions), and the references: each
    learner without sharing (D²CBRL-DQN's own case bases; IDQN) and DQN_Sh(CBR). ``radius``
    and ``budget`` are a third of the profile's grid side (cells, cases)."""
    faults: tuple[tuple[str, dict[str, Any]], ...] = (
        ("drop_prob=0.25", {"channel.drop_prob": 0.25}),
        ("drop_prob=0.5", {"channel.drop_prob": 0.5}),
        ("drop_prob=0.75", {"channel.drop_prob": 0.75}),
        ("drop_prob=1.0", {"channel.drop_prob": 1.0}),
        ("delay=5", {"channel.delay": 5}),
        ("delay=20", {"channel.delay": 20}),
        (f"range_limit={radius:g}", {"channel.range_limit": radius}),
        (f"case_budget={budget}", {"channel.case_budget": budget}),
    )
    cases = (
        Variant("no sharing", {"algo": "d2cbrl", "sharing": False}),
        Variant("dqn_sh_cbr", {"algo": "dqn_sh_cbr"}),
        Variant("perfect", {"algo": "d2cbrl"}),  # drop 0, delay 0, unlimited range and budget
        *(Variant(name, {"algo": "d2cbrl", **fault}) for name, fault in faults),
    )
    transitions = (
        Variant("idqn", {"algo": "idqn"}),  # shared replay without sharing
        Variant("shared_replay perfect", {"algo": "shared_replay"}),
        *(
            Variant(f"shared_replay {name}", {"algo": "shared_replay", **fault})
            for name, fault in faults
        ),
    )
    return cases + transitions


def _with_axis_values(
    profiles: Mapping[str, Scale], values: Mapping[str, Mapping[str, tuple[Any, ...]]]
) -> dict[str, Scale]:
    """``profiles`` with per-profile ``axis_values`` (profile → axis name → values)."""
    return {
        name: Scale(scale.seeds, scale.overrides, {**scale.axis_values, **values.get(name, {})})
        for name, scale in profiles.items()
    }


STUDIES["exp-comm"] = Experiment(
    name="exp-comm",
    description="D²CBRL-DQN and shared replay over an unreliable radio: each fault of the "
    "channel alone (drop probability, delay, range limit, case budget — in transitions for "
    "shared replay), beside no sharing, IDQN and DQN_Sh(CBR); no coordinates",
    artefacts=(),
    axes=(Variants("channel", _comm_variants(10.0, 10)),),  # paper: G = 30
    profiles=_with_axis_values(
        _NOCOORDS,
        {
            "quick": {"channel": _comm_variants(5.0, 5)},  # G = 15
            "smoke": {"channel": _comm_variants(3.0, 3)},  # G = 8
        },
    ),
)


def _memory_variants(caps: tuple[int, ...]) -> tuple[Variant, ...]:
    """Unbounded memory, each cap K (lowest trust evicted first), then Experiment 2's other way
    to bound a memory beside them: the decay rule δ⁰ ∈ {0, 0.3} (unbounded; the default 0.1 is
    the first variant)."""
    return (
        Variant("K=∞", {}),
        *(Variant(f"K={k}", {"cbr.max_cases": k}) for k in caps),
        Variant("δ⁰=0", {"cbr.delta_zero": 0.0}),
        Variant("δ⁰=0.3", {"cbr.delta_zero": 0.3}),
    )


STUDIES["exp-memory"] = Experiment(
    name="exp-memory",
    description="bounded memories: DQN_Sh(CBR) and D²CBRL-DQN with at most K cases per case "
    "base, K ∈ {unbounded, 100, 50, 20}, beside Experiment 2's decay rule δ⁰ ∈ {0, 0.3}; no "
    "coordinates",
    artefacts=(),
    axes=(
        Axis("algo", "algo", ("dqn_sh_cbr", "d2cbrl")),
        Variants("memory", _memory_variants((100, 50, 20))),
    ),
    # The smoke runs' bases hold tens of cases: smaller caps, so that eviction runs there.
    profiles=_with_axis_values(_NOCOORDS, {"smoke": {"memory": _memory_variants((20, 10, 5))}}),
)
STUDIES["exp-scale"] = Experiment(
    name="exp-scale",
    description="team size: the three learners with N ∈ {2, 3, 4, 5} agents (the paper's "
    "Section VI-A sizes); no coordinates",
    artefacts=(),
    axes=(_ALGOS, Axis("n_agents", "env.n_agents", (2, 3, 4, 5))),
    profiles=_NOCOORDS,
)
STUDIES["exp-shifts"] = Experiment(
    name="exp-shifts",
    description="kinds of shift: the three learners under each shift schedule (full resample, "
    "target only, obstacles only, drifting obstacles); no coordinates",
    artefacts=(),
    axes=(_ALGOS, Axis("shift_schedule", "env.shift_schedule", SHIFT_SCHEDULES)),
    profiles=_NOCOORDS,
)
# Beyond the paper: which kind of sharing helps — none (IDQN; D²CBRL-DQN without its channel),
# parameters (one network), transitions (shared replay), cases (a central base; broadcast).
# One experiment over coordinates on/off and N ∈ {2, 4}, so all settings share one profile:
# Experiment 1 without coordinates' (500 episodes at paper size, the longer of the two, so
# that the harder reading converges too; quick 150 episodes of 30 per layout), with N set by
# the axis.
_SHARING_LEARNERS = Variants(
    "learner",
    (
        Variant("idqn", {"algo": "idqn"}),
        Variant("param_sharing", {"algo": "param_sharing"}),
        Variant("shared_replay", {"algo": "shared_replay"}),
        Variant("dqn_sh_cbr", {"algo": "dqn_sh_cbr"}),
        Variant("d2cbrl", {"algo": "d2cbrl"}),
        Variant("d2cbrl_no_sharing", {"algo": "d2cbrl", "sharing": False}),
    ),
)
STUDIES["exp-sharing"] = Experiment(
    name="exp-sharing",
    description="which sharing helps: none, parameters, transitions or cases; with and "
    "without coordinates; N ∈ {2, 4}; 500 episodes",
    artefacts=(),
    axes=(
        _SHARING_LEARNERS,
        Axis("global_coords", "env.global_coords", (True, False)),
        Axis("n_agents", "env.n_agents", (2, 4)),
    ),
    profiles={
        "paper": Scale(5, {"episodes": 500}),
        "quick": Scale(2, _QUICK_EXP12),
        "smoke": Scale(1, _SMOKE_EXP12),
    },
)


#: Every experiment a sweep can run: the paper's four, then the studies beyond them.
ALL_EXPERIMENTS: dict[str, Experiment] = {**PAPER_EXPERIMENTS, **STUDIES}


def get_experiment(name: str) -> Experiment:
    """The experiment called ``name``; ValueError naming the valid ones otherwise."""
    if name not in ALL_EXPERIMENTS:
        raise ValueError(
            f"unknown experiment {name!r}; choose one of: {', '.join(ALL_EXPERIMENTS)}"
        )
    return ALL_EXPERIMENTS[name]


def experiment_runs(
    name: str, profile: str = "paper", seeds: Sequence[int] | None = None
) -> list[RunSpec]:
    """Every :class:`RunSpec` of experiment ``name`` under ``profile`` (seed-major order).

    ``seeds`` replaces the profile's seeds ``0 … k−1``. Unknown names → ValueError.
    """
    return get_experiment(name).runs(profile, seeds)


def experiment_configs(
    name: str, profile: str = "paper", seeds: Sequence[int] | None = None
) -> list[TrainConfig]:
    """The configs of :func:`experiment_runs`, in the same order."""
    return [run.config for run in experiment_runs(name, profile, seeds)]
