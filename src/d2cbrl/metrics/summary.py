"""``summarize``: every per-run metric of one episode table, as ``summary.json`` holds them."""

from __future__ import annotations

from typing import Any

import numpy as np

from d2cbrl.episodes import check_table
from d2cbrl.metrics._checks import _check_length_factor, _check_threshold, _check_window
from d2cbrl.metrics.after_shift import (
    RECOVERY_THRESHOLD,
    RECOVERY_WINDOW,
    average_adaptation_after_shift,
    average_post_shift_anatomy,
    average_recovery_after_shift,
)
from d2cbrl.metrics.per_run import (
    Table,
    _per_agent_mean,
    average_reward,
    average_steps_to_convergence,
    stored_cases,
    stored_cases_team,
    success_rate,
    total_steps,
)

__all__ = ["summarize"]


def summarize(
    table: Table,
    *,
    convergence_window: int = 10,
    length_factor: float = 2.0,
    recovery_window: int = RECOVERY_WINDOW,
    recovery_threshold: float = RECOVERY_THRESHOLD,
) -> dict[str, Any]:
    """All per-run metrics as a JSON-ready dict (plain float/int/None/list; for summary.json).

    Keys: ``average_reward``, ``success_rate``, ``average_steps_to_convergence``,
    ``unconverged_layouts`` ((agent, layout) pairs), ``recovery_after_shift`` (None without
    a shift), ``censored_recoveries``, ``stored_cases`` (per agent), ``stored_cases_team``
    (None for a table without ``team_case_base_size``), ``n_episodes``, ``n_agents``,
    ``total_steps``, and per agent (ascending index) ``per_agent_average_reward`` and
    ``per_agent_success_rate``.

    Adaptation per shift (None without a shift): ``zero_shot_success_after_shift`` and
    ``success_auc20_after_shift`` (:func:`average_adaptation_after_shift`; the recovery is
    ``recovery_after_shift``), and over the first :data:`POST_SHIFT_EPISODES` episodes after
    each shift ``post_shift_failure_rate``, ``post_shift_collisions`` (per episode),
    ``post_shift_case_collision_share`` (also None for a table without ``case_collisions``
    or without a post-shift collision) and ``post_shift_length``
    (:func:`average_post_shift_anatomy`).
    """
    _check_window(convergence_window, "convergence_window")
    _check_length_factor(length_factor)
    _check_window(recovery_window, "recovery_window")
    _check_threshold(recovery_threshold, "recovery_threshold")
    a = check_table(table)
    convergence = average_steps_to_convergence(a, convergence_window, length_factor)
    recovery = average_recovery_after_shift(a, recovery_window, recovery_threshold)
    adaptation = average_adaptation_after_shift(a, recovery_window, recovery_threshold)
    post_shift = average_post_shift_anatomy(a)
    return {
        "average_reward": average_reward(a),
        "success_rate": success_rate(a),
        "average_steps_to_convergence": convergence.mean,
        "unconverged_layouts": convergence.unconverged,
        "recovery_after_shift": recovery.mean,
        "censored_recoveries": recovery.censored,
        "stored_cases": stored_cases(a),
        "stored_cases_team": stored_cases_team(a),
        "n_episodes": int(np.unique(a["episode"]).size),
        "n_agents": int(np.unique(a["agent"]).size),
        "total_steps": total_steps(a),
        "per_agent_average_reward": [float(v) for v in _per_agent_mean(a, "return")],
        "per_agent_success_rate": [float(v) for v in _per_agent_mean(a, "success")],
        "zero_shot_success_after_shift": adaptation.zero_shot,
        "success_auc20_after_shift": adaptation.auc20,
        "post_shift_failure_rate": post_shift.failure_rate,
        "post_shift_collisions": post_shift.collisions,
        "post_shift_case_collision_share": post_shift.case_collision_share,
        "post_shift_length": post_shift.length,
    }
