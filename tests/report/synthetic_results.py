"""A synthetic results folder, laid out as the sweep writes one (docs/design.md#run-folder), for the
report tests.

Runs are made without training: plausible episode tables (learning within each layout, a drop
at every shift, better algorithms learn faster) written with the project's own writers, and
``summary.json`` = ``metrics.summarize`` of them, exactly as ``train`` writes it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from d2cbrl import episodes, metrics
from d2cbrl.config import TrainConfig
from d2cbrl.io import atomic_write_json

QUALITY = {("idqn", True): 0.15, ("dqn_sh_cbr", True): 0.6, ("d2cbrl", True): 0.8}
QUALITY[("d2cbrl", False)] = 0.45


def synthetic_rows(
    config: TrainConfig, quality: float, team: bool = False
) -> list[dict[str, int | float]]:
    """One row per agent and episode; ``quality`` in (0, 1] sets how fast and how well it learns.

    17 columns, as train writes them today; ``team=True``: also ``case_collisions`` and
    ``team_case_base_size`` (the sum of the agents' bases, as for d2cbrl), the current schema.
    """
    rng = np.random.default_rng([config.seed, int(quality * 1000), config.env.n_agents])
    # (seeded by the run and its quality only: the same run always gets the same rows)
    env = config.env
    rows: list[dict[str, int | float]] = []
    cap = (150.0 if config.cbr.delta_zero == 0 else 50.0) * (
        0.8 if config.algo == "dqn_sh_cbr" else 1
    )
    for episode in range(config.episodes):
        layout, t = divmod(episode, env.shift_every)
        progress = 1.0 - np.exp(-t * quality / 4.0)
        shortest = 6 + 2 * layout
        for agent in range(env.n_agents):
            success = int(rng.random() < 0.05 + 0.9 * quality * progress)
            if success:
                length = int(shortest * (1 + 3 * (1 - progress)) + rng.integers(0, 3))
            else:
                length = env.max_steps
            collisions = int(rng.integers(0, 3)) if not success else 0
            case_base = (
                0
                if config.algo == "idqn"
                else int(cap * (1 - np.exp(-episode / 8.0)) + rng.integers(0, 5))
            )
            rows.append(
                {
                    "episode": episode,
                    "agent": agent,
                    "return": float(-length + 50 * success - 50 * collisions),
                    "length": length,
                    "success": success,
                    "collisions": collisions,
                    "n_random": length // 3,
                    "n_case": length // 3,
                    "n_dqn": length - 2 * (length // 3),
                    "cases_reused": 1,
                    "case_base_size": case_base,
                    "messages_sent": success,
                    "messages_received": 0,
                    "epsilon_case": 0.9 * 0.95**episode,
                    "epsilon_dqn": 0.9 * 0.95**episode,
                    "layout": layout,
                    "shortest_path": shortest,
                }
            )
        if team:
            episode_rows = rows[-env.n_agents :]
            total = sum(int(r["case_base_size"]) for r in episode_rows)
            for r in episode_rows:
                r["case_collisions"] = min(int(r["collisions"]), 1)
                r["team_case_base_size"] = total
                r["conflicts"] = int(r["collisions"]) // 2
                r["n_case_stale"] = int(r["n_case"]) // 2
                r["n_case_received"] = int(r["n_case"]) // 3
                r["stale_cases_held"] = int(r["case_base_size"]) // 2
                r["received_cases_held"] = int(r["case_base_size"]) // 3
                r["cases_opposed"] = 1 - int(r["success"])
                r["cases_decayed_in_use"] = int(r["layout"]) % 2
                r["trust_interference"] = 0.1 * r["cases_opposed"]
                r["cases_received"] = 3 * int(r["messages_received"])
                r["received_added"] = int(r["messages_received"])
                r["received_replaced"] = int(r["messages_received"]) // 2
                r["own_cases_trust"] = 0.5 if r["case_base_size"] else 0.0
                r["received_cases_trust"] = 0.4 if r["received_cases_held"] else 0.0
    if team:
        rows = [{c: r[c] for c in episodes.EPISODE_COLUMNS} for r in rows]
    return rows


def write_run(
    experiment_dir: Path,
    config: TrainConfig,
    *,
    finished: bool = True,
    quality: float | None = None,
    team: bool = False,
) -> Path:
    """A run folder as ``train`` writes it; unfinished = no summary.json and half the rows."""
    run_dir = experiment_dir / config.run_id()
    if quality is None:
        quality = QUALITY[(config.algo, config.sharing)] * (1 - 0.1 * config.cbr.delta_zero)
        # Exp. 3's harder settings: more agents and bigger grids; sharing helps with them.
        hardness = (config.env.n_agents - 2) / 12 + (config.env.grid_size - 10) / 40
        quality *= 1 - hardness * (0.3 if config.sharing else 0.8)
    rows = synthetic_rows(config, quality, team)
    atomic_write_json(
        run_dir / "config.json",
        {"run_id": config.run_id(), "config": config.to_dict(), "versions": {"python": "3"}},
    )
    if finished:
        episodes.write_episodes_csv(rows, run_dir / "episodes.csv")
        atomic_write_json(run_dir / "summary.json", metrics.summarize(rows))
    else:
        episodes.write_episodes_csv(rows[: len(rows) // 2], run_dir / "episodes.csv")
    return run_dir


def base_config(**changes: Any) -> TrainConfig:
    """The synthetic runs' shared settings: 20 episodes, a shift every 10."""
    settings: dict[str, Any] = {"episodes": 20, "env.shift_every": 10, "env.max_steps": 60}
    settings.update(changes)
    return TrainConfig().replace(**settings)


def exp3_config(n_agents: int, grid_size: int, sharing: bool, seed: int) -> TrainConfig:
    """A synthetic run of one Fig. 6 cell: D²CBRL-DQN with or without sharing."""
    return base_config(
        algo="d2cbrl",
        sharing=sharing,
        seed=seed,
        **{"env.n_agents": n_agents, "env.grid_size": grid_size, "env.n_obstacles": 5},
    )


def write_sweep(experiment_dir: Path, name: str, configs: Sequence[TrainConfig]) -> None:
    """sweep.json as the sweep layer writes it (profile "smoke")."""
    atomic_write_json(
        experiment_dir / "sweep.json",
        {
            "experiment": name,
            "profile": "smoke",
            "runs": [
                {"run_id": c.run_id(), "label": {"algo": c.algo, "seed": c.seed}, "config": {}}
                for c in configs
            ],
        },
    )


SEEDS = (0, 1)
EXP3_N = (2, 4)
EXP3_G = (10, 15)


def make_results(root: Path) -> Path:
    """All four experiments (two seeds each), one unfinished run in exp1-nocoords, one run in
    sweep.json of exp2 that never started, and exp3 without sweep.json."""
    algos = ("idqn", "dqn_sh_cbr", "d2cbrl")
    for name, coords in (("exp1-coords", True), ("exp1-nocoords", False)):
        configs = [
            base_config(algo=a, seed=s, **{"env.global_coords": coords})
            for a in algos
            for s in SEEDS
        ]
        for c in configs:
            write_run(root / name, c)
        write_sweep(root / name, name, configs)
    write_run(
        root / "exp1-nocoords",
        base_config(algo="d2cbrl", seed=7),
        finished=False,
    )
    exp2 = [
        base_config(algo=a, seed=s, **{"cbr.delta_zero": d})
        for a in ("dqn_sh_cbr", "d2cbrl")
        for d in (0.0, 0.3)
        for s in SEEDS
    ]
    for c in exp2:
        write_run(root / "exp2", c)
    write_sweep(root / "exp2", "exp2", [*exp2, base_config(algo="d2cbrl", seed=9)])
    for n in EXP3_N:
        for g in EXP3_G:
            for sharing in (True, False):
                for s in SEEDS:
                    write_run(root / "exp3", exp3_config(n, g, sharing, s))
    return root
