"""Hand-made episode rows for the tests of d2cbrl.episodes and d2cbrl.metrics."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from d2cbrl.episodes import EPISODE_COLUMNS, V1_COLUMNS

Row = dict[str, Any]


def make_row(
    episode: int,
    agent: int,
    *,
    v1: bool = False,
    schema: Sequence[str] = EPISODE_COLUMNS,
    **overrides: Any,
) -> Row:
    """A valid row of ``schema`` (the current one; ``v1=True``: the first schema, before the
    added columns); overrides set the columns a test is about."""
    row: Row = {
        "episode": episode,
        "agent": agent,
        "return": 0.0,
        "length": 10,
        "success": 1,
        "collisions": 0,
        "case_collisions": 0,
        "conflicts": 0,
        "n_random": 0,
        "n_case": 0,
        "n_case_stale": 0,
        "n_case_received": 0,
        "n_dqn": 10,
        "cases_reused": 0,
        "cases_opposed": 0,
        "cases_decayed_in_use": 0,
        "trust_interference": 0.0,
        "case_base_size": 0,
        "team_case_base_size": 0,
        "stale_cases_held": 0,
        "received_cases_held": 0,
        "cases_received": 0,
        "received_added": 0,
        "received_replaced": 0,
        "own_cases_trust": 0.0,
        "received_cases_trust": 0.0,
        "messages_sent": 0,
        "messages_received": 0,
        "epsilon_case": 0.5,
        "epsilon_dqn": 0.5,
        "layout": 0,
        "shortest_path": 10,
    }
    schema = V1_COLUMNS if v1 else tuple(schema)
    row = {k: row[k] for k in schema}
    row.update(overrides)
    assert tuple(row) == schema
    return row
