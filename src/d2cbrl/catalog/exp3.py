"""Experiment 3 (the paper's §VI-D): D²CBRL-DQN with and without case sharing over team size N
× grid side G — Fig. 6 and its claims, tested across the (N, G) cells."""

from __future__ import annotations

from d2cbrl.catalog.grid import Axis, Experiment, Scale
from d2cbrl.catalog.page import (
    MIN_FOR_VERDICT,
    ClaimSpec,
    ClaimsTable,
    Fig6Table,
    HeatmapFigure,
    Page,
    learner,
)
from d2cbrl.catalog.profiles import SMOKE_NETWORK

__all__ = ["EXP3"]

_D2 = learner("d2cbrl")


_CELLS = ("env.n_agents", "env.grid_size")  # a Fig. 6 cell: one (N, G)


def _fig6_claims() -> tuple[ClaimSpec, ...]:
    """§VI-D: "enabling case sharing yields consistent performance gains in both metrics, with
    improvements growing as N and G increase" — tested across the (N, G) cells, one gain of
    sharing over no sharing per cell: the mean gain (bootstrap CI over cells), the cells where
    sharing is better (sign test), and the gains' rank trend against N and against G."""
    claims = []
    alone = learner("d2cbrl", sharing=False)
    for metric, unit, label in (
        ("success_rate", "pp", "Success rate"),
        ("average_reward", "reward", "Avg Reward"),
    ):
        claims += [
            ClaimSpec(
                f"{label} gain from sharing, mean over (N, G) cells",
                metric,
                "mean",
                unit,
                paper_text="“consistent performance gains”",
                bootstrap_key=f"fig6:{label}",
                ours=_D2,
                baseline=alone,
                cells=_CELLS,
            ),
            ClaimSpec(
                f"{label}: cells where sharing is better",
                metric,
                "positive",
                "cells",
                paper_text="“consistent”",
                ours=_D2,
                baseline=alone,
                cells=_CELLS,
            ),
            *(
                ClaimSpec(
                    f"{label} gain grows with {name}",
                    metric,
                    "spearman_rho",
                    "rho",
                    paper_text="“growing as N and G increase”",
                    along=field,
                    along_name=name,
                    ours=_D2,
                    baseline=alone,
                    cells=_CELLS,
                )
                for field, name in zip(_CELLS, ("N", "G"), strict=True)
            ),
        ]
    return tuple(claims)


_EXP3_PAGE = Page(
    title="Experiment 3 — case sharing over team sizes and grid sizes",
    reproduces="Fig. 6",
    artefacts=("fig6",),
    tables=(
        Fig6Table(
            "fig6_table",
            "Fig. 6 — D²CBRL-DQN with / without case sharing over team size N and grid G (exp3)",
        ),
        ClaimsTable(
            "fig6_claims",
            "Fig. 6 — what case sharing gains across team sizes and grids: the claims and ours",
            _fig6_claims(),
            paper_header="Paper (text, §VI-D)",
            notes=(
                "A cell: one (N, G) with D²CBRL-DQN runs both with and without sharing; its gain "
                "is the mean over the seeds both hold of sharing − no sharing (they meet the "
                "same layouts). Mean gain: percentile-bootstrap 95 % CI over cells. Cells "
                "better: exact sign test, one-sided. Grows with N (G): Spearman's ρ of the "
                "cells' gains against N (G), one-sided p. Holds?: yes at p < 0.05 (or a CI "
                f"above zero); a verdict needs ≥ {MIN_FOR_VERDICT} cells, and a trend "
                f"≥ {MIN_FOR_VERDICT} values of N or G. The paper prints no numbers for Fig. 6.",
            ),
        ),
    ),
    figures=(
        HeatmapFigure(
            "fig6a",
            "average_reward",
            caption="Fig. 6a — average rewards: with experience sharing (left), without (right)",
            title="Fig. 6a — Average rewards",
        ),
        HeatmapFigure(
            "fig6b",
            "success_rate",
            caption="Fig. 6b — average success rate: with experience sharing (left), without "
            "(right)",
            title="Fig. 6b — Average success rate",
        ),
    ),
)


EXP3 = Experiment(
    name="exp3",
    description="D²CBRL-DQN with vs without case sharing over team size N × grid side G, "
    "no coordinates, 20 obstacles, 300 episodes",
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
                **SMOKE_NETWORK,
                "env.global_coords": False,
            },
            axis_values={"grid_size": (5, 6, 7, 8)},
        ),
    },
    page=_EXP3_PAGE,
)
