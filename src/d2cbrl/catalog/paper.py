"""The paper's published numbers, as data (Section VI of the paper).

Every value is copied verbatim from the paper's Section VI; the comment beside each names
where. Success rates are in percent, as the paper prints them.

The paper's prose quotes some numbers that differ slightly from its own tables (e.g. Table I
gives IDQN's reward as −880.49, the text says −880.6; Table II's steps give a 60.7 % reduction,
the text says 60.5 %). Both are kept, so the report can show either: :data:`TABLE_I` /
:data:`TABLE_II` hold the tables, :data:`CLAIMS` the text.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = [
    "CLAIMS",
    "FIG5_DELTA_ZERO_ACTIVE",
    "FIG5_STORED_CASES",
    "FIG5_STORED_CASES_REDUCTION",
    "PAPER_TABLES",
    "TABLE_I",
    "TABLE_II",
    "Claim",
    "PaperRow",
    "PaperValue",
]


class PaperValue(NamedTuple):
    """One published number: ``mean`` and, where the paper prints one, ``± std``."""

    mean: float
    std: float | None = None


class PaperRow(NamedTuple):
    """One algorithm's row of Table I or II (success rate in percent, no std published)."""

    avg_reward: PaperValue
    avg_steps: PaperValue
    success_rate: PaperValue


# Table I, "Performance metrics with global-coordinate" (§VI-B): N = 2, 30×30, 300 episodes,
# five seeds per algorithm. Keys are our algorithm ids (config.ALGORITHMS).
TABLE_I: dict[str, PaperRow] = {
    "idqn": PaperRow(PaperValue(-880.49, 284.8), PaperValue(969.38, 248.8), PaperValue(0.96)),
    "dqn_sh_cbr": PaperRow(PaperValue(74.53, 133.2), PaperValue(283.13, 84.9), PaperValue(68.82)),
    "d2cbrl": PaperRow(PaperValue(96.34, 188.1), PaperValue(274.78, 124.5), PaperValue(74.34)),
}

# Table II, "Performance metrics without global-coordinate" (§VI-B): same, 500 episodes.
TABLE_II: dict[str, PaperRow] = {
    "idqn": PaperRow(PaperValue(-1341.47, 241.5), PaperValue(1346.34, 243.1), PaperValue(10.71)),
    "dqn_sh_cbr": PaperRow(PaperValue(32.32, 183.7), PaperValue(587.33, 338.6), PaperValue(30.62)),
    "d2cbrl": PaperRow(PaperValue(200.91, 65.3), PaperValue(529.27, 120.9), PaperValue(65.05)),
}

#: Report table name → the paper table it reproduces.
PAPER_TABLES: dict[str, dict[str, PaperRow]] = {"table1": TABLE_I, "table2": TABLE_II}

# Fig. 5 (§VI-C, text under the figure): "For D²CBRL-DQN, the average drops from 125.3
# (without decayment) to 41.3 (with decayment), resulting in a 3.03× reduction in memory usage";
# "We set δ⁰ = 0 to disable decayment, and used δ⁰ = 0.3 to highlight its impact."
# Keys: (algorithm, δ⁰). The paper prints no number for DQN_Sh(CBR), nor for Fig. 5b or Fig. 6.
FIG5_DELTA_ZERO_ACTIVE = 0.3
FIG5_STORED_CASES: dict[tuple[str, float], float] = {
    ("d2cbrl", 0.0): 125.3,
    ("d2cbrl", FIG5_DELTA_ZERO_ACTIVE): 41.3,
}
FIG5_STORED_CASES_REDUCTION = 3.03  # "a 3.03× reduction" (§VI-C); 125.3 / 41.3 = 3.034


class Claim(NamedTuple):
    """A number the paper's prose states about a comparison (not a table cell)."""

    id: str
    text: str  # what is claimed, in the paper's words
    value: float  # as printed in the text
    unit: str  # "%", "pp", "reward" or "×"


# §VI-B, paragraph after Fig. 3 (Table I, with coordinates): "D²CBRL-DQN reduces the average
# number of steps by 71.7% compared to IDQN, flips the average reward from -880.6 to +96.8,
# and increases the success rate by 73.3 percentage points."
# §VI-B, paragraph before Table II (without coordinates): "reduces the average number of steps
# by 60.5% compared to IDQN, flips the average reward from -1340.6 to +195.2, and increases the
# success rate by 54.3 percentage points."
CLAIMS: dict[str, tuple[Claim, ...]] = {
    "table1": (
        Claim("steps_reduction", "Avg Steps reduction, D²CBRL-DQN vs. IDQN", 71.7, "%"),
        Claim("reward_from", "Avg Reward of IDQN (“flips from”)", -880.6, "reward"),
        Claim("reward_to", "Avg Reward of D²CBRL-DQN (“… to”)", 96.8, "reward"),
        Claim("success_gain", "Success rate gain, D²CBRL-DQN − IDQN", 73.3, "pp"),
    ),
    "table2": (
        Claim("steps_reduction", "Avg Steps reduction, D²CBRL-DQN vs. IDQN", 60.5, "%"),
        Claim("reward_from", "Avg Reward of IDQN (“flips from”)", -1340.6, "reward"),
        Claim("reward_to", "Avg Reward of D²CBRL-DQN (“… to”)", 195.2, "reward"),
        Claim("success_gain", "Success rate gain, D²CBRL-DQN − IDQN", 54.3, "pp"),
    ),
}
