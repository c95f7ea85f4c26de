"""The studies beyond the paper: each grid, its profiles and its report page.

==========================  ==============================================  ==================
study                       grid (paper profile)                            report section
==========================  ==============================================  ==================
``readings-coords``,        Experiment 1 under both collision rules (and,   generic
``readings-nocoords``,      without coordinates, ε_d ∈ {0.5, 1.5, 2.5} for
``readings-nocoords-cbr``   the case-based learners): the readings of the
                            paper the comparison hinges on
``exp-sharing``             learner ∈ {idqn, param_sharing, shared_replay,  Tables I/II style,
                            dqn_sh_cbr, d2cbrl, d2cbrl_no_sharing} ×        P(better), curves
                            coords ∈ {on, off} × N ∈ {2, 4}; 500 ep × 5     per setting
                            seeds = 120 runs
``exp-comm``                D²CBRL-DQN and shared replay under each         success, reward,
                            channel fault alone (drop, delay, range,        recovery, bytes vs
                            budget: one-factor sweeps from the perfect      fault
                            channel) + no sharing, IDQN and DQN_Sh(CBR);
                            500 ep × 5 seeds = 100 runs
``exp-memory``              {dqn_sh_cbr, d2cbrl} × (max_cases ∈ {∞, 100,    cases, bytes vs
                            50, 20} + δ⁰ ∈ {0, 0.3} unbounded); 500 ep × 5  success, reward
                            seeds = 60 runs
``exp-scale``               the three learners × N ∈ {2, 3, 4, 5}; 60 runs  P(better), a panel
                                                                            per N
``exp-shifts``              the three learners × the four shift schedules;  P(better), a panel
                            60 runs                                         per schedule
``exp-pogema``              exp-sharing's six learners × targets ∈          P(better), ISR, CSR,
                            {shared, per_agent} × N ∈ {2, 8} on POGEMA's    SoC, makespan, a
                            random 32×32 maps (density 0.3, a new map every panel per setting
                            100 episodes); 500 ep × 5 seeds = 120 runs
==========================  ==============================================  ==================

All but ``readings-coords``, ``exp-sharing`` and ``exp-pogema`` run on Experiment 1's
no-coordinates profiles (the paper's harder setting, and Experiment 2's). The readings'
(collision=stay, ε_d=1.5) is Experiment 1 itself.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from d2cbrl.catalog.grid import Axis, Experiment, Scale, Variant, Variants
from d2cbrl.catalog.page import (
    ALGO_LABELS,
    MAX_CURVES,
    SUMMARY_METRICS,
    TABLE_METRICS,
    ClaimSpec,
    ClaimsTable,
    CurvesPerSetting,
    FaultFigure,
    ImprovementTable,
    MemoryFigure,
    MetricsTable,
    Page,
    SettingPanels,
)
from d2cbrl.catalog.paper_experiments import PAPER_EXPERIMENTS
from d2cbrl.catalog.profiles import (
    CASE_LEARNER_AXIS,
    PAPER_LEARNERS,
    QUICK_EXP12,
    SMOKE_EXP12,
    SMOKE_NETWORK,
)
from d2cbrl.config import CASE_LEARNERS, SHIFT_SCHEDULES

__all__ = ["IMPROVEMENT_TITLE", "STUDIES"]

# The readings of the paper the comparison hinges on (docs/design.md#collisions,
# docs/design.md#retrieval): Experiment 1 again, with the collision rule and (without
# coordinates, for the case-based learners, the only ones it touches) the retrieval radius ε_d
# as axes. Same profiles as Experiment 1.
_COLLISION = Axis("collision", "env.collision", ("stay", "terminate"))
STUDIES: dict[str, Experiment] = {}
STUDIES["readings-coords"] = Experiment(
    name="readings-coords",
    description="Experiment 1 with coordinates under both collision rules (stay, terminate)",
    axes=(PAPER_LEARNERS, _COLLISION),
    profiles=PAPER_EXPERIMENTS["exp1-coords"].profiles,
)
STUDIES["readings-nocoords"] = Experiment(
    name="readings-nocoords",
    description="Experiment 1 without coordinates: IDQN under both collision rules (ε_d "
    "does not touch it)",
    axes=(Axis("algo", "algo", ("idqn",)), _COLLISION),
    profiles=PAPER_EXPERIMENTS["exp1-nocoords"].profiles,
)
STUDIES["readings-nocoords-cbr"] = Experiment(
    name="readings-nocoords-cbr",
    description="Experiment 1 without coordinates: the two case-based learners under both "
    "collision rules and ε_d ∈ {0.5 (exact match), 1.5, 2.5}",
    axes=(
        CASE_LEARNER_AXIS,
        _COLLISION,
        Axis("epsilon_d", "cbr.epsilon_d", (0.5, 1.5, 2.5)),
    ),
    profiles=PAPER_EXPERIMENTS["exp1-nocoords"].profiles,
)


_NOCOORDS = PAPER_EXPERIMENTS["exp1-nocoords"].profiles


IMPROVEMENT_TITLE = "Probability of improvement of D²CBRL-DQN over each learner, per setting"


def _per_setting_page(name: str, title: str, settings: tuple[str, ...]) -> Page:
    """A study compared per setting: its summary table, the probability of improvement of
    D²CBRL-DQN over each learner of a setting, and success and reward curves a panel per
    setting."""
    slug = name.replace("-", "_")
    return Page(
        title=title,
        settings=settings,
        tables=(
            MetricsTable(f"{slug}_table", f"Summary of `{name}`", SUMMARY_METRICS),
            ImprovementTable(f"{slug}_poi", IMPROVEMENT_TITLE),
        ),
        figures=tuple(
            SettingPanels(
                f"{slug}_{stem}",
                column,
                caption=f"{name}: {what} per episode, a panel per setting",
                title=f"{name} — {what} per episode",
                ylabel=ylabel,
            )
            for stem, column, what, ylabel in (
                ("success", "success", "success rate", "Success rate"),
                ("reward", "return", "average reward", "Average reward"),
            )
        ),
        readme_metrics=(),
    )


# Which kind of sharing helps — none (IDQN; D²CBRL-DQN without its channel),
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
    axes=(
        _SHARING_LEARNERS,
        Axis("global_coords", "env.global_coords", (True, False)),
        Axis("n_agents", "env.n_agents", (2, 4)),
    ),
    profiles={
        "paper": Scale(5, {"episodes": 500}),
        "quick": Scale(2, QUICK_EXP12),
        "smoke": Scale(1, SMOKE_EXP12),
    },
    page=Page(
        title="Which sharing helps — cases vs transitions vs parameters (beyond the paper)",
        settings=("env.global_coords", "env.n_agents"),
        tables=(
            *(
                MetricsTable(
                    f"exp_sharing_{'coords' if coords else 'nocoords'}",
                    f"Table {style} style — which sharing helps, "
                    f"{'with' if coords else 'without'} global coordinates",
                    TABLE_METRICS,
                    first_column="Algorithm",
                    where={"env.global_coords": coords},
                    unconverged_note=True,
                )
                for coords, style in ((True, "I"), (False, "II"))
            ),
            ImprovementTable("exp_sharing_poi", IMPROVEMENT_TITLE),
        ),
        figures=(CurvesPerSetting("exp_sharing", "exp-sharing", max_conditions=MAX_CURVES),),
        readme_metrics=(),
    ),
)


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
    axes=(Variants("channel", _comm_variants(10.0, 10)),),  # paper: G = 30
    profiles=_with_axis_values(
        _NOCOORDS,
        {
            "quick": {"channel": _comm_variants(5.0, 5)},  # G = 15
            "smoke": {"channel": _comm_variants(3.0, 3)},  # G = 8
        },
    ),
    page=Page(
        title="Unreliable radios",
        tables=(
            MetricsTable(
                "exp_comm_table",
                "`exp-comm`: D²CBRL-DQN and shared replay under each channel fault (beyond the "
                "paper)",
                ("success_rate", "average_reward", "recovery_after_shift", "sent_kib_bound"),
                notes=(
                    "Sent KiB / episode (≤): an upper bound from the episode table — each "
                    "broadcast counted at min(the sender's episode length, the case budget) "
                    "items. A case is its problem (4·F·F bytes, + 16 with coordinates) plus five "
                    "8-byte fields; exact when the trajectory has no loop. Shared replay sends "
                    "transitions: two views (and positions) plus five 8-byte fields each, exact.",
                ),
            ),
            MetricsTable(
                "exp_comm_received",
                "`exp-comm`: what becomes of the cases D²CBRL-DQN receives, and the failures no "
                "case took part in (beyond the paper)",
                (
                    "success_rate",
                    "case_free_share",
                    "case_free_success",
                    "failures_without_cases",
                    "cases_received",
                    "received_added_share",
                    "received_replaced_share",
                    "received_step_share",
                    "received_cases_trust",
                    "own_cases_trust",
                ),
                where={"algo": "d2cbrl"},
                notes=(
                    "Per agent-episode (docs/design.md#metrics): the cases delivered to the "
                    "agent; of them, those its Retain added as a new problem and those that "
                    "replaced the stored case of their problem (the rest were not stored: the "
                    "problem was stored with as few steps to go); of its steps on a case's "
                    "action, those on a case another agent produced; the mean trust of the "
                    "received and of its own cases it holds after Retain. No case step: the "
                    "agent-episodes in which no action came from a case — their share, their "
                    "success rate, and their share of the failed agent-episodes. Runs written "
                    "before the received-case columns have no value for the received-case rows.",
                ),
            ),
        ),
        figures=(
            FaultFigure(
                "exp_comm_faults",
                caption="exp-comm: success, reward, recovery after shift and KiB sent against "
                "each channel fault",
                title="exp-comm — D²CBRL-DQN and shared replay under each channel fault",
            ),
        ),
        readme_metrics=("sent_kib_bound",),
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
    axes=(
        CASE_LEARNER_AXIS,
        Variants("memory", _memory_variants((100, 50, 20))),
    ),
    # The smoke runs' bases hold tens of cases: smaller caps, so that eviction runs there.
    profiles=_with_axis_values(_NOCOORDS, {"smoke": {"memory": _memory_variants((20, 10, 5))}}),
    page=Page(
        title="Bounded memories",
        tables=(
            MetricsTable(
                "exp_memory_table",
                "`exp-memory`: bounded memories, cases and bytes (beyond the paper)",
                (
                    "stored_cases",
                    "stored_kib",
                    "stored_cases_team",
                    "stored_kib_team",
                    "success_rate",
                    "average_reward",
                ),
                notes=(
                    "KiB = cases × (problem bytes + 40): the problem is the 4·F·F view (+ 16 "
                    "bytes with coordinates), plus five 8-byte fields (action, trust, steps to "
                    "go, source, episode).",
                ),
            ),
        ),
        figures=(
            MemoryFigure(
                "exp_memory_memory",
                caption="exp-memory: success and reward against the memory held",
                title="exp-memory — success and reward vs memory",
            ),
        ),
        readme_metrics=("stored_kib", "stored_kib_team"),
    ),
)
STUDIES["exp-scale"] = Experiment(
    name="exp-scale",
    description="team size: the three learners with N ∈ {2, 3, 4, 5} agents (the paper's "
    "Section VI-A sizes); no coordinates",
    axes=(PAPER_LEARNERS, Axis("n_agents", "env.n_agents", (2, 3, 4, 5))),
    profiles=_NOCOORDS,
    page=_per_setting_page("exp-scale", "Team size", ("env.n_agents",)),
)
STUDIES["exp-shifts"] = Experiment(
    name="exp-shifts",
    description="kinds of shift: the three learners under each shift schedule (full resample, "
    "target only, obstacles only, drifting obstacles); no coordinates",
    axes=(PAPER_LEARNERS, Axis("shift_schedule", "env.shift_schedule", SHIFT_SCHEDULES)),
    profiles=_NOCOORDS,
    page=_per_setting_page("exp-shifts", "Kinds of shift", ("env.shift_schedule",)),
)


# A remedy for the stale-case loop, beyond the paper (docs/design.md#distrust-on-collision):
# the two case-based learners under the paper's rule (keep) and with a case distrusted by the
# agent it ran into an obstacle (distrust), in both of Experiment 1's settings, each at its own
# sizes (with coordinates the quick profile has fewer episodes), so that every "keep" run is
# Experiment 1's own (one id, one folder's files). The paper profile: without coordinates only.
def _exp1_settings(profile: str) -> tuple[Variant, ...]:
    """Experiment 1's two settings under ``profile``, each with its profile's overrides."""
    return tuple(
        Variant(name, dict(PAPER_EXPERIMENTS[experiment].scale(profile).overrides))
        for name, experiment in (("coords", "exp1-coords"), ("nocoords", "exp1-nocoords"))
    )


def _exp1_scale(profile: str, settings: tuple[Variant, ...]) -> Scale:
    """Experiment 1's seeds under ``profile``, over ``settings`` of :func:`_exp1_settings`."""
    seeds = PAPER_EXPERIMENTS["exp1-nocoords"].scale(profile).seeds
    return Scale(seeds, {}, {"setting": settings})


_ON_COLLISION_PAGE = "exp_on_collision"


def _on_collision(algo: str, rule: str) -> dict[str, Any]:
    """The match of ``algo`` under ``rule``, without coordinates (both profiles have it)."""
    return {"algo": algo, "cbr.on_collision": rule, "env.global_coords": False}


_BEYOND = "— (beyond the paper)"
# The remedy's questions, without coordinates, each paired over the seeds (the same layouts):
# does distrust cut the post-shift collisions, does it raise success, and does it turn the
# ordering of the two learners?
_ON_COLLISION_CLAIMS = (
    *(
        ClaimSpec(
            f"Distrust {verb} {ALGO_LABELS[algo]}'s {what}",
            metric,
            statistic,
            unit,
            ours=_on_collision(algo, "distrust"),
            baseline=_on_collision(algo, "keep"),
            paper_text=_BEYOND,
        )
        for verb, what, metric, statistic, unit in (
            ("cuts", "post-shift collisions", "post_shift_collisions", "reduction", "%"),
            ("raises", "success rate", "success_rate", "difference", "pp"),
        )
        for algo in CASE_LEARNERS
    ),
    ClaimSpec(
        "Under distrust D²CBRL-DQN's success rate beats DQN_Sh(CBR)'s",
        "success_rate",
        "difference",
        "pp",
        ours=_on_collision("d2cbrl", "distrust"),
        baseline=_on_collision("dqn_sh_cbr", "distrust"),
        paper_text=_BEYOND,
    ),
)
STUDIES["exp-on-collision"] = Experiment(
    name="exp-on-collision",
    description="a remedy for the stale-case loop: DQN_Sh(CBR) and D²CBRL-DQN with a case that "
    "runs an agent into an obstacle kept (the paper) or distrusted by that agent (barred for "
    "the rest of the episode, revised as failed); Experiment 1 with and without coordinates "
    "(paper profile: without)",
    axes=(
        CASE_LEARNER_AXIS,
        Axis("on_collision", "cbr.on_collision", ("keep", "distrust")),
        Variants("setting", _exp1_settings("paper")),
    ),
    profiles={
        "paper": _exp1_scale("paper", _exp1_settings("paper")[1:]),
        "quick": _exp1_scale("quick", _exp1_settings("quick")),
        "smoke": _exp1_scale("smoke", _exp1_settings("smoke")),
    },
    page=Page(
        title="Distrusting a case that collides (a remedy beyond the paper)",
        settings=("env.global_coords", "cbr.on_collision"),
        tables=(
            MetricsTable(
                f"{_ON_COLLISION_PAGE}_table",
                "`exp-on-collision`: the paper's rule (keep) beside distrust on collision "
                "(beyond the paper)",
                (
                    "success_rate",
                    "average_reward",
                    "recovery_after_shift",
                    "post_shift_collisions",
                    "post_shift_case_collision_share",
                ),
                notes=(
                    "Post-shift collisions: per agent and episode, over the first 10 episodes "
                    "after each shift; from cases: the share of them on a case's action. "
                    "keep is the paper's algorithm (Experiment 1's own runs); distrust bars a "
                    "case from the retrievals of the agent it ran into an obstacle for the "
                    "rest of the episode and revises it for that agent as reused in a failed "
                    "episode.",
                ),
            ),
            ImprovementTable(f"{_ON_COLLISION_PAGE}_poi", IMPROVEMENT_TITLE),
            ClaimsTable(
                f"{_ON_COLLISION_PAGE}_claims",
                "`exp-on-collision`: what distrust does, without coordinates (paired over seeds; "
                "beyond the paper)",
                _ON_COLLISION_CLAIMS,
                paper_header="Paper",
            ),
        ),
        figures=tuple(
            SettingPanels(
                f"{_ON_COLLISION_PAGE}_{stem}",
                column,
                caption=f"exp-on-collision: {what} per episode, a panel per setting",
                title=f"exp-on-collision — {what} per episode",
                ylabel=ylabel,
            )
            for stem, column, what, ylabel in (
                ("success", "success", "success rate", "Success rate"),
                ("collisions", "collisions", "collisions", "Collisions per episode"),
            )
        ),
        readme_metrics=("post_shift_collisions", "post_shift_case_collision_share"),
    ),
)


# POGEMA's maps (d2cbrl.env.pogema): does case sharing still help on the benchmark of the field,
# with each agent its own goal? exp-sharing's six learners, the shared target (the paper's task)
# and per-agent targets (POGEMA's), N ∈ {2, 8}.
#
# Paper profile: POGEMA's random maps at the size its own benchmarks start from, 32×32 with
# obstacle density 0.3 (POGEMA's default GridConfig density; a maze-like map where detours
# matter, unlike ShiftGrid's 2 % of cells), a new map (starts and targets with it) every 100
# episodes as in the paper, the paper's 500 episodes, horizon, rewards and network; one update
# per agent and step (Algorithm 1).
#
# Quick profile, sized to at most ~3,000 CPU-seconds for all 72 runs on this project's 2-core
# machine, and to finish in about an hour there while other jobs share it. Measured first: one
# N = 8 run on 16×16 maps, 90 episodes of POGEMA's default 64-step horizon, costs 135 CPU-s
# with one update per agent and step, 38–40 with one every 4th step (N = 2: 48), ~2,800 for the
# study — too long beside the other jobs. So: 12×12 maps at the same density, a 48-step
# horizon (four times the side), 60 episodes with a new map every
# 30 (one shift, measured per agent; ε decays as in Experiment 1's quick profile, reaching the
# paper's value just before the shift), three seeds (so that claims get verdicts). At N = 8
# the agents update every 4th step (dqn.train_frequency = 4): the team then makes as many
# updates per step as at N = 2, so the N = 8 cells compare the learners at a quarter of
# Algorithm 1's updates per agent.
_POGEMA_TARGETS = Axis("targets", "env.pogema.targets", ("shared", "per_agent"))


def _pogema_teams(train_frequency_at_8: int) -> Variants:
    """N ∈ {2, 8}; at N = 8 with ``train_frequency_at_8`` environment steps per update."""
    eight: dict[str, Any] = {"env.n_agents": 8}
    if train_frequency_at_8 != 1:
        eight["dqn.train_frequency"] = train_frequency_at_8
    return Variants("n_agents", (Variant("N=2", {"env.n_agents": 2}), Variant("N=8", eight)))


POGEMA_PAPER = {"episodes": 500, "env.kind": "pogema"}  # the defaults: 32×32, 0.3, n = 100
POGEMA_QUICK = {
    "episodes": 60,
    "env.kind": "pogema",
    "env.shift_every": 30,
    "env.pogema.height": 12,
    "env.pogema.width": 12,
    "env.max_steps": 48,
    "exploration.decay": 0.95 ** (100 / 30),
}
POGEMA_SMOKE = {
    "episodes": 4,
    "env.kind": "pogema",
    "env.shift_every": 2,
    "env.pogema.height": 8,
    "env.pogema.width": 8,
    "env.max_steps": 16,
    "exploration.decay": 0.95 ** (100 / 2),
    **SMOKE_NETWORK,
}
_POGEMA_METRICS = (
    "success_rate",
    "isr",
    "csr",
    "sum_of_costs",
    "makespan",
    "conflicts",
    "average_reward",
    "recovery_after_shift",
    "stored_cases",
)
STUDIES["exp-pogema"] = Experiment(
    name="exp-pogema",
    description="POGEMA's random maps (32×32, density 0.3, a new map every 100 episodes): "
    "which sharing helps with a shared target and with per-agent targets, N ∈ {2, 8}",
    axes=(_SHARING_LEARNERS, _POGEMA_TARGETS, _pogema_teams(1)),
    profiles={
        "paper": Scale(5, POGEMA_PAPER),
        "quick": Scale(3, POGEMA_QUICK, {"n_agents": _pogema_teams(4).values}),
        "smoke": Scale(1, POGEMA_SMOKE),
    },
    page=Page(
        title="POGEMA maps: shared and per-agent targets (beyond the paper)",
        settings=("env.pogema.targets", "env.n_agents"),
        tables=(
            MetricsTable(
                "exp_pogema_table",
                "`exp-pogema`: the paper's metrics and POGEMA's on its random maps",
                _POGEMA_METRICS,
                notes=(
                    "ISR: the share of the team that reached its goal in an episode, CSR: 1 "
                    "when all of it did, SoC: the sum of the agents' episode lengths (an agent "
                    "that reaches its goal leaves, POGEMA's on_target=finish), makespan: the "
                    "longest; per run the mean over episodes. Every episode has a row per agent, "
                    "so a run's mean ISR is its success rate. Conflicts: moves blocked by "
                    "another agent, per agent and episode. Stored cases: the agent's case base, "
                    "its own cases and those received.",
                ),
            ),
            ImprovementTable("exp_pogema_poi", IMPROVEMENT_TITLE),
            ImprovementTable(
                "exp_pogema_poi_per_agent",
                "Probability of improvement of D²CBRL-DQN over each learner with per-agent "
                "targets, over both team sizes",
                where={"env.pogema.targets": "per_agent"},
                overall_only=True,
            ),
        ),
        figures=tuple(
            SettingPanels(
                f"exp_pogema_{stem}",
                column,
                caption=f"exp-pogema: {what} per episode, a panel per setting",
                title=f"exp-pogema — {what} per episode",
                ylabel=ylabel,
            )
            for stem, column, what, ylabel in (
                ("success", "success", "success rate", "Success rate"),
                ("reward", "return", "average reward", "Average reward"),
            )
        ),
        readme_metrics=("csr", "sum_of_costs", "makespan"),
        readme_tables=("exp_pogema_poi_per_agent",),
    ),
)
