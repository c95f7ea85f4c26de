"""The paper's metrics, computed from the episode table (paper §VI-A; docs/design.md#metrics).

The episode table (its schema, validation and file format) is :mod:`d2cbrl.episodes`. This
module turns a table into the numbers of the paper's Tables I/II and figures, and aggregates
them over seeds:

===============================  ===========================================================
metric                           definition (per run)
===============================  ===========================================================
:func:`average_reward`           mean episode return over all (agent, episode) rows
:func:`success_rate`             fraction of (agent, episode) rows that reached the target
:func:`steps_to_convergence`     per (agent, layout): env steps before the first run of W good
                                 episodes (success and length ≤ 2 × shortest path)
:func:`recovery_after_shift`     per (agent, layout ≥ 1): episodes from the shift until the
                                 rolling success rate over W episodes first reaches 0.8
:func:`adaptation_after_shift`   per (agent, layout ≥ 1): that recovery, the zero-shot success
                                 (first episode of the layout) and the AUC20 (mean success over
                                 its first 20 episodes)
:func:`post_shift_anatomy`       per (agent, layout ≥ 1), over the first 10 episodes of the
                                 layout: failure rate, collisions and the case-action ones,
                                 episode length
:func:`stored_cases`             mean case-base size over all rows (per agent)
:func:`stored_cases_team`        mean number of cases the whole team holds, over episodes
===============================  ===========================================================

POGEMA's benchmark metrics per episode (:mod:`.benchmark`): :func:`isr`, :func:`csr`,
:func:`sum_of_costs`, :func:`makespan`, their means over a run (:func:`average_benchmark`), and
:func:`conflicts_per_agent_episode`.

Over seeds: :func:`mean_std` (the paper's "±"), :func:`iqm` and :func:`bootstrap_ci`
(rliable's interquartile mean, ``scipy.stats.trim_mean``, with a percentile-bootstrap
confidence interval, ``scipy.stats.bootstrap``); between two conditions,
:func:`probability_of_improvement` P(X > Y) with :func:`probability_of_improvement_ci`
(rliable's, Agarwal et al. 2021). Across settings (Fig. 6's (N, G) cells): :func:`sign_test`
(are the gains more often positive?) and :func:`rank_trend` (do they grow with N or G?
Spearman's ρ).

Modules: :mod:`.per_run` (the paper's per-run metrics), :mod:`.after_shift` (adaptation after
each shift), :mod:`.benchmark` (POGEMA's), :mod:`.summary` (``summarize``: all of them, as
``summary.json`` holds them), :mod:`.over_seeds` (statistics over seeds and across settings) and
:mod:`.interference` (what other agents' outcomes do in Revise to the cases an agent reused;
beyond the paper) and :mod:`.received` (what becomes of the cases an agent receives, and the
agent-episodes no case took part in; beyond the paper); every name is importable from
``d2cbrl.metrics`` itself.

Every metric takes a table as rows, as columns or as validated :class:`~d2cbrl.episodes.Episodes`;
it is validated once (:func:`~d2cbrl.episodes.check_table`), and :func:`summarize` hands the
validated table to each metric, so nothing is checked twice.
"""

from __future__ import annotations

from d2cbrl.metrics.after_shift import (
    AUC_EPISODES,
    POST_SHIFT_BINS,
    POST_SHIFT_EPISODES,
    RECOVERY_THRESHOLD,
    RECOVERY_WINDOW,
    Adaptation,
    AdaptationSummary,
    PostShift,
    PostShiftSummary,
    Recovery,
    RecoverySummary,
    ShiftMeans,
    adaptation_after_shift,
    average_adaptation_after_shift,
    average_post_shift_anatomy,
    average_recovery_after_shift,
    by_episode_after_shift,
    post_shift_anatomy,
    recovery_after_shift,
    shift_means,
)
from d2cbrl.metrics.benchmark import (
    BenchmarkSummary,
    average_benchmark,
    conflicts_per_agent_episode,
    csr,
    isr,
    makespan,
    sum_of_costs,
)
from d2cbrl.metrics.interference import (
    INTERFERENCE_COLUMNS,
    InterferenceSummary,
    has_interference,
    interference_by_layout,
    interference_summary,
)
from d2cbrl.metrics.over_seeds import (
    SeedAggregate,
    SignTest,
    Trend,
    aggregate_over_seeds,
    average_probability_of_improvement,
    average_probability_of_improvement_ci,
    bootstrap_ci,
    iqm,
    mean_std,
    paired_bootstrap_ci,
    probability_of_improvement,
    probability_of_improvement_ci,
    rank_trend,
    sign_test,
    trim_mean,
)
from d2cbrl.metrics.per_run import (
    Convergence,
    ConvergenceSummary,
    average_episode_length,
    average_reward,
    average_steps_to_convergence,
    per_agent_average_reward,
    per_agent_success_rate,
    steps_to_convergence,
    stored_cases,
    stored_cases_team,
    success_rate,
    total_steps,
)
from d2cbrl.metrics.received import (
    RECEIVED_COLUMNS,
    CaseFree,
    ReceivedCases,
    case_free,
    received_cases,
)
from d2cbrl.metrics.summary import summarize

__all__ = [
    "AUC_EPISODES",
    "INTERFERENCE_COLUMNS",
    "POST_SHIFT_BINS",
    "POST_SHIFT_EPISODES",
    "RECEIVED_COLUMNS",
    "RECOVERY_THRESHOLD",
    "RECOVERY_WINDOW",
    "Adaptation",
    "AdaptationSummary",
    "BenchmarkSummary",
    "CaseFree",
    "Convergence",
    "ConvergenceSummary",
    "InterferenceSummary",
    "PostShift",
    "PostShiftSummary",
    "ReceivedCases",
    "Recovery",
    "RecoverySummary",
    "SeedAggregate",
    "ShiftMeans",
    "SignTest",
    "Trend",
    "adaptation_after_shift",
    "aggregate_over_seeds",
    "average_adaptation_after_shift",
    "average_benchmark",
    "average_episode_length",
    "average_post_shift_anatomy",
    "average_probability_of_improvement",
    "average_probability_of_improvement_ci",
    "average_recovery_after_shift",
    "average_reward",
    "average_steps_to_convergence",
    "bootstrap_ci",
    "by_episode_after_shift",
    "case_free",
    "conflicts_per_agent_episode",
    "csr",
    "has_interference",
    "interference_by_layout",
    "interference_summary",
    "iqm",
    "isr",
    "makespan",
    "mean_std",
    "paired_bootstrap_ci",
    "per_agent_average_reward",
    "per_agent_success_rate",
    "post_shift_anatomy",
    "probability_of_improvement",
    "probability_of_improvement_ci",
    "rank_trend",
    "received_cases",
    "recovery_after_shift",
    "shift_means",
    "sign_test",
    "steps_to_convergence",
    "stored_cases",
    "stored_cases_team",
    "success_rate",
    "sum_of_costs",
    "summarize",
    "total_steps",
    "trim_mean",
]
