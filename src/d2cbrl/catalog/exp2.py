"""Experiment 2 (the paper's §VI-C): the decay rule δ⁰ ∈ {0, 0.3} for the two case-based
learners — Fig. 5, the paper's stored-case averages and its claims about the decay rule."""

from __future__ import annotations

import math

from d2cbrl.catalog import paper
from d2cbrl.catalog.grid import Axis, Experiment, Scale
from d2cbrl.catalog.page import (
    ALGO_LABELS,
    ClaimSpec,
    ClaimsTable,
    DecayLevelsTable,
    Fig5aFigure,
    Fig5bFigure,
    MetricsTable,
    Page,
    PaperCell,
    learner,
)
from d2cbrl.catalog.profiles import CASE_LEARNER_AXIS, QUICK_EXP12, SMOKE_EXP12

__all__ = ["EXP2"]


_EXP2_DELTA_ZERO = (0.0, paper.FIG5_DELTA_ZERO_ACTIVE)

#: §VI-C: "activating the decayment rule slightly reduces reward and step performance but
#: significantly lowers the number of stored cases … with minimal performance loss" — said of
#: both learners; each change as (metric, unit, label, the words, claimed sign of on − off).
_FIG5_CHANGES = (
    ("average_reward", "reward", "Avg Reward change", "“slightly reduces”", -1.0),
    (
        "average_episode_length",
        "steps",
        "Avg Steps change (episode length)",
        "“slightly reduces step performance”",
        +1.0,
    ),
    ("success_rate", "pp", "Success rate change", "“minimal performance loss”", -1.0),
)


def _fig5_claims() -> tuple[ClaimSpec, ...]:
    """§VI-C's claims about the decay rule, per learner, from δ⁰ = 0 to each active δ⁰ of the
    grid: the stored-case reduction (the paper's 3.03× for D²CBRL-DQN, 125.3 → 41.3;
    "significantly lowers" for both) and the small cost in reward, steps and success
    (:data:`_FIG5_CHANGES`, each tested on its claimed side)."""
    stored, active = paper.FIG5_STORED_CASES, paper.FIG5_DELTA_ZERO_ACTIVE
    claims = []
    for algo in ("d2cbrl", "dqn_sh_cbr"):
        off = learner(algo, where={"cbr.delta_zero": 0.0})
        for delta_zero in _EXP2_DELTA_ZERO[1:]:
            on = learner(algo, where={"cbr.delta_zero": delta_zero})
            papers = algo == "d2cbrl" and math.isclose(delta_zero, active)
            name = f"{ALGO_LABELS[algo]}, δ⁰ = 0 → {delta_zero:g}"
            claims.append(
                ClaimSpec(
                    f"Stored-case reduction, {name}",
                    "stored_cases",
                    "ratio",
                    "×",
                    ours=on,
                    baseline=off,
                    paper_text=(
                        paper.FIG5_STORED_CASES_REDUCTION if papers else "“significantly lowers”"
                    ),
                    paper_derived=(
                        stored[("d2cbrl", 0.0)] / stored[("d2cbrl", active)] if papers else None
                    ),
                )
            )
            claims += [
                ClaimSpec(
                    f"{label}, {name} {'<' if direction < 0 else '>'} 0",
                    metric,
                    "difference",
                    unit,
                    ours=on,
                    baseline=off,
                    paper_text=words,
                    direction=direction,
                )
                for metric, unit, label, words, direction in _FIG5_CHANGES
            ]
    return tuple(claims)


_EXP2_PAGE = Page(
    title="Experiment 2 — effect of the decay rule δ⁰",
    reproduces="Fig. 5",
    artefacts=("fig5a", "fig5b"),
    tables=(
        MetricsTable(
            "fig5_table",
            "Fig. 5 — decay rule δ⁰: stored cases, reward and success rate (exp2)",
            ("stored_cases", "stored_cases_team", "average_reward", "success_rate"),
            paper=tuple(
                PaperCell(
                    learner(algo, where={"cbr.delta_zero": delta_zero}),
                    "stored_cases",
                    paper.PaperValue(value),
                )
                for (algo, delta_zero), value in paper.FIG5_STORED_CASES.items()
            ),
            notes=(
                "Stored cases per agent: the case base each agent uses (DQN_Sh(CBR): the one "
                "shared base); team: all the cases the team holds (D²CBRL-DQN: the sum of the N "
                "bases). — : runs written before the team count existed.",
                "Paper: only Fig. 5a's stored-case averages of D²CBRL-DQN are printed (§VI-C), "
                "without saying per agent or for the team (shown beside per agent); Fig. 5b has "
                "no numbers in the text.",
            ),
        ),
        ClaimsTable(
            "fig5_claims",
            "Fig. 5 — what the decay rule δ⁰ changes: the paper's claims and ours",
            _fig5_claims(),
            derived_header="Paper (from 125.3 and 41.3)",
        ),
        DecayLevelsTable(
            "fig5_levels",
            "Fig. 5 beside the other δ⁰ of its setting in these results (beyond the paper)",
            (
                "stored_cases",
                "stored_cases_team",
                "success_rate",
                "average_reward",
                "recovery_after_shift",
            ),
            notes=(
                "Each condition's runs as its own experiment reports them (same numbers and "
                "CIs); in brackets the experiments that hold those runs. Experiment 1 without "
                "coordinates is Experiment 2's setting at the default δ⁰ = 0.1 (the paper's "
                "parameter list), with the same seeds and so the same layouts.",
            ),
        ),
    ),
    figures=(
        Fig5aFigure(
            "fig5a",
            caption="Fig. 5a — average number of stored cases, per agent (left) and team (right)",
            title="Fig. 5a — Average number of stored cases, per agent and team",
            paper=tuple(
                (delta_zero, value)
                for (algo, delta_zero), value in paper.FIG5_STORED_CASES.items()
                if algo == "d2cbrl"
            ),
        ),
        Fig5bFigure(
            "fig5b",
            caption="Fig. 5b — average rewards and success rate",
            title="Fig. 5b — Average rewards and success rate",
        ),
    ),
)


EXP2 = Experiment(
    name="exp2",
    description="the decay rule: δ⁰ ∈ {0, 0.3} for DQN_Sh(CBR) and D²CBRL-DQN, 2 agents, "
    "no coordinates, 500 episodes",
    axes=(
        CASE_LEARNER_AXIS,
        Axis("delta_zero", "cbr.delta_zero", (0.0, 0.3)),
    ),
    profiles={
        "paper": Scale(15, {"episodes": 500, "env.n_agents": 2, "env.global_coords": False}),
        "quick": Scale(
            2,
            {
                **QUICK_EXP12,
                "env.n_agents": 2,
                "env.global_coords": False,
            },
        ),
        "smoke": Scale(
            1,
            {
                **SMOKE_EXP12,
                "env.n_agents": 2,
                "env.global_coords": False,
            },
        ),
    },
    page=_EXP2_PAGE,
)
