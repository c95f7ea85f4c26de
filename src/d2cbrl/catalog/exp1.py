"""Experiment 1 (the paper's §VI-B): the three learners with and without global coordinates —
Tables I and II, Figs. 3 and 4, and the claims of the text about them."""

from __future__ import annotations

from d2cbrl.catalog import paper
from d2cbrl.catalog.grid import Experiment, Scale
from d2cbrl.catalog.page import (
    ALGO_LABELS,
    TABLE_METRICS,
    ClaimSpec,
    ClaimsTable,
    Curves,
    MetricsTable,
    Page,
    PaperCell,
    learner,
)
from d2cbrl.catalog.profiles import PAPER_LEARNERS, QUICK_EXP12, SMOKE_EXP12

__all__ = ["EXP1_COORDS", "EXP1_NOCOORDS"]

_IDQN, _D2 = learner("idqn"), learner("d2cbrl")


_AMBIGUOUS_STEPS = (
    "† The paper's “Avg Steps” is defined as steps to convergence (§VI-A (ii)), yet in both "
    "of its tables IDQN's Avg Reward ≈ −Avg Steps, as an average episode length would give; "
    "the paper's value is shown beside both of our readings."
)


def _reduction(before: float, after: float) -> float:
    """Relative reduction in percent, 100 · (before − after) / before."""
    return 100.0 * (before - after) / before


def _table_cells(published: dict[str, paper.PaperRow]) -> tuple[PaperCell, ...]:
    """Table I / II's numbers beside ours: reward, steps (beside both of our readings, with
    the footnote :data:`_AMBIGUOUS_STEPS`) and success rate, per algorithm."""
    cells = []
    for algo, row in published.items():
        cells += [
            PaperCell(learner(algo), "average_reward", row.avg_reward),
            PaperCell(learner(algo), "average_steps_to_convergence", row.avg_steps, " †"),
            PaperCell(learner(algo), "average_episode_length", row.avg_steps, " †"),
            PaperCell(learner(algo), "success_rate", row.success_rate),
        ]
    return tuple(cells)


def _exp1_claims(table: str) -> tuple[ClaimSpec, ...]:
    """The claims of §VI-B about Table I (``"table1"``) or II: the text's relative claims
    (the steps reduction on both readings of "Avg Steps", the reward "flip", the success
    gain), the orderings of the table (D²CBRL-DQN above DQN_Sh(CBR) above IDQN in reward and
    success rate), and the faster adaptation after each shift that Figs. 3–4 illustrate
    (fewer recovery episodes than each baseline). ``paper_derived`` recomputes each from the
    table, which the text does not always match (71.65 % vs. 71.7 %)."""
    said = {c.id: c for c in paper.CLAIMS[table]}
    published = paper.PAPER_TABLES[table]
    p_idqn, p_d2 = published["idqn"], published["d2cbrl"]
    roman = {"table1": "I", "table2": "II"}[table]
    steps, gain = said["steps_reduction"], said["success_gain"]
    claims = [
        ClaimSpec(
            f"{steps.text} — ours as {reading}",
            metric,
            "reduction",
            "%",
            ours=_D2,
            baseline=_IDQN,
            paper_text=steps.value,
            paper_derived=_reduction(p_idqn.avg_steps.mean, p_d2.avg_steps.mean),
        )
        for metric, reading in (
            ("average_steps_to_convergence", "steps to convergence"),
            ("average_episode_length", "episode length"),
        )
    ]
    claims += [
        ClaimSpec(
            said[claim_id].text,
            "average_reward",
            "value",
            "reward",
            ours=learner(algo),
            paper_text=said[claim_id].value,
            paper_derived=published[algo].avg_reward.mean,
        )
        for claim_id, algo in (("reward_from", "idqn"), ("reward_to", "d2cbrl"))
    ]
    claims.append(
        ClaimSpec(
            gain.text,
            "success_rate",
            "difference",
            "pp",
            ours=_D2,
            baseline=_IDQN,
            paper_text=gain.value,
            paper_derived=p_d2.success_rate.mean - p_idqn.success_rate.mean,
        )
    )
    for metric, unit, label, field in (
        ("average_reward", "reward", "Avg Reward", "avg_reward"),
        ("success_rate", "pp", "Success rate", "success_rate"),
    ):
        for high, low in (("d2cbrl", "dqn_sh_cbr"), ("dqn_sh_cbr", "idqn")):
            claims.append(
                ClaimSpec(
                    f"Ordering: {label}, {ALGO_LABELS[high]} − {ALGO_LABELS[low]} > 0",
                    metric,
                    "difference",
                    unit,
                    ours=learner(high),
                    baseline=learner(low),
                    paper_text=f"Table {roman}'s order",
                    paper_derived=getattr(published[high], field).mean
                    - getattr(published[low], field).mean,
                )
            )
    claims += [
        ClaimSpec(
            f"Faster adaptation: recovery after shift, {ALGO_LABELS[algo]} − D²CBRL-DQN > 0",
            "recovery_after_shift",
            "difference",
            "episodes",
            ours=learner(algo),
            baseline=_D2,
            paper_text="“adapts faster” (Figs. 3–4)",
        )
        for algo in ("idqn", "dqn_sh_cbr")
    ]
    return tuple(claims)


def _exp1_page(coords: bool) -> Page:
    table, fig = ("table1", "fig3") if coords else ("table2", "fig4")
    roman, n = ("I", "3") if coords else ("II", "4")
    setting = "with global coordinates" if coords else "without global coordinates"
    experiment = "exp1-coords" if coords else "exp1-nocoords"
    return Page(
        title=f"Experiment 1 — {setting}",
        reproduces=f"Table {roman} and Fig. {n}",
        artefacts=(table, f"{fig}a", f"{fig}b"),
        tables=(
            MetricsTable(
                table,
                f"Table {roman} — performance {setting} ({experiment}): ours vs. paper",
                TABLE_METRICS,
                first_column="Algorithm",
                paper=_table_cells(paper.PAPER_TABLES[table]),
                notes=(_AMBIGUOUS_STEPS,),
                unconverged_note=True,
            ),
            ClaimsTable(
                f"{table}_claims",
                f"Table {roman} — the paper's claims in the text vs. ours",
                _exp1_claims(table),
                derived_header=f"Paper (from its Table {roman})",
            ),
        ),
        figures=(
            Curves(
                f"{fig}a",
                "return",
                caption=f"Fig. {n}a — average rewards {setting}",
                title=f"Fig. {n}a — Average rewards {setting}",
                ylabel="Average reward per episode",
            ),
            Curves(
                f"{fig}b",
                "length",
                caption=f"Fig. {n}b — average steps {setting}",
                title=f"Fig. {n}b — Average steps {setting}",
                ylabel="Average steps per episode",
            ),
        ),
    )


EXP1_COORDS = Experiment(
    name="exp1-coords",
    description="IDQN vs DQN_Sh(CBR) vs D²CBRL-DQN, 2 agents, with global coordinates, "
    "300 episodes",
    axes=(PAPER_LEARNERS,),
    profiles={
        "paper": Scale(5, {"episodes": 300, "env.n_agents": 2, "env.global_coords": True}),
        "quick": Scale(
            3,  # three seeds: the claims of Tables I–II need ≥ 3 for a verdict
            {
                **QUICK_EXP12,
                "episodes": 90,
                "env.n_agents": 2,
                "env.global_coords": True,
            },
        ),
        "smoke": Scale(
            1,
            {
                **SMOKE_EXP12,
                "episodes": 6,
                "env.n_agents": 2,
                "env.global_coords": True,
            },
        ),
    },
    page=_exp1_page(coords=True),
)


EXP1_NOCOORDS = Experiment(
    name="exp1-nocoords",
    description="IDQN vs DQN_Sh(CBR) vs D²CBRL-DQN, 2 agents, without global coordinates, "
    "500 episodes",
    axes=(PAPER_LEARNERS,),
    profiles={
        "paper": Scale(5, {"episodes": 500, "env.n_agents": 2, "env.global_coords": False}),
        "quick": Scale(
            3,  # as exp1-coords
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
    page=_exp1_page(coords=False),
)
