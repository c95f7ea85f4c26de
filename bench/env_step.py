"""ShiftGrid step throughput with random actions, and how little it depends on the grid size.

Run ``python bench/env_step.py`` (about 15 s). For N ∈ {2, 8} agents and G ∈ {10, 30} (the
paper's 9×9 view and 20 obstacles), it times every ``env.step`` (observations with views,
rewards, infos) under uniform random actions.

A step costs more when more agents are still on the grid, and on a small grid random walkers
reach the target sooner, so raw steps/s mixes the grid size with the number of active agents.
The G-ratio therefore compares steps taken with all N agents active; episodes are truncated at
50 steps so that such steps are plentiful on both grids. Configs run in interleaved rounds and
the median round is reported, so all numbers come from one run on one machine. Target: cost
per step at G=30 / G=10 ≤ 1.2 for each N.

With the ``pogema`` extra installed it then times POGEMA on a 32×32 random map (density 0.3,
the same 9×9 view, N ∈ {2, 8}) two ways, interleaved in the same rounds: bare POGEMA through
its own PettingZoo API (``parallel_env(GridConfig(...))``, float32 views) and the adapter
:class:`~d2cbrl.env.pogema.PogemaEnv` (uint8 views, collisions, conflicts, the paper's reward),
beside ShiftGrid at G = 30. Targets: the adapter at ≥ 50 % of bare POGEMA's step rate, and a
reset within a layout ≤ 2 ms (bare POGEMA rebuilds its grid at every reset).
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from d2cbrl.env import ShiftGrid

AGENT_COUNTS = (2, 8)
GRID_SIZES = (10, 30)
MAX_STEPS = 50
ROUNDS = 7
STEPS_PER_ROUND = 3000
RATIO_TARGET = 1.2
POGEMA_SIZE, POGEMA_DENSITY, POGEMA_STEPS = 32, 0.3, 64
POGEMA_RATE_TARGET = 0.5  # adapter steps/s ÷ bare POGEMA steps/s
RESET_TARGET_MS = 2.0


def run_round(env: Any, rng: np.random.Generator, steps: int) -> tuple[float, float, float]:
    """Seconds per step: with all agents active, over all steps, and for the whole loop."""
    full_time, full_steps, all_time = 0.0, 0, 0.0
    n_actions = int(env.action_space(env.possible_agents[0]).n)
    loop_start = time.perf_counter()
    for _ in range(steps):
        if not env.agents:
            env.reset()
        all_active = len(env.agents) == env.n_agents
        actions = dict(
            zip(env.agents, rng.integers(n_actions, size=len(env.agents)).tolist(), strict=True)
        )
        start = time.perf_counter()
        env.step(actions)
        elapsed = time.perf_counter() - start
        all_time += elapsed
        if all_active:
            full_time += elapsed
            full_steps += 1
    loop = (time.perf_counter() - loop_start) / steps
    return full_time / full_steps, all_time / steps, loop


def main() -> None:
    configs = [(n, g) for n in AGENT_COUNTS for g in GRID_SIZES]
    envs = {(n, g): ShiftGrid(grid_size=g, n_agents=n, max_steps=MAX_STEPS) for n, g in configs}
    rngs = {key: np.random.default_rng(0) for key in configs}
    for key, env in envs.items():
        env.reset(seed=0)
        run_round(env, rngs[key], 300)  # warm up
    samples: dict[tuple[int, int], list[tuple[float, float, float]]] = {k: [] for k in configs}
    for _ in range(ROUNDS):
        for key in configs:  # interleaved, so drift in machine speed hits every config alike
            samples[key].append(run_round(envs[key], rngs[key], STEPS_PER_ROUND))

    full, mixed, loop = (
        {key: statistics.median(s[i] for s in samples[key]) for key in configs} for i in range(3)
    )
    print(
        "| N agents | G | µs / step, all N active | steps / s, all N active "
        "| steps / s, all steps | steps / s incl. actions + resets |"
    )
    print("|---:|---:|---:|---:|---:|---:|")
    for key in configs:
        n, g = key
        print(
            f"| {n} | {g} | {full[key] * 1e6:.1f} | {1 / full[key]:,.0f} "
            f"| {1 / mixed[key]:,.0f} | {1 / loop[key]:,.0f} |"
        )
    print()
    print(f"| N agents | cost per step G=30 / G=10, all N active (target ≤ {RATIO_TARGET}) |")
    print("|---:|---:|")
    for n in AGENT_COUNTS:
        ratio = full[(n, 30)] / full[(n, 10)]
        verdict = "ok" if ratio <= RATIO_TARGET else "ABOVE TARGET"
        print(f"| {n} | {ratio:.2f} ({verdict}) |")
    print()
    pogema_table()


class _BarePogema:
    """POGEMA's own PettingZoo API, with the attributes :func:`run_round` reads."""

    def __init__(self, n_agents: int) -> None:
        from pogema import GridConfig
        from pogema.integrations.pettingzoo import parallel_env

        config = GridConfig(
            num_agents=n_agents,
            size=POGEMA_SIZE,
            density=POGEMA_DENSITY,
            obs_radius=4,
            max_episode_steps=POGEMA_STEPS,
            seed=0,
        )
        self.env = parallel_env(config)
        self.n_agents = n_agents
        self.possible_agents = self.env.possible_agents
        self.action_space = self.env.action_space
        self.agents: list[str] = []

    def reset(self, seed: int | None = None) -> None:
        self.env.reset(seed=seed)
        self.agents = self.env.agents

    def step(self, actions: dict[str, int]) -> None:
        self.env.step(actions)
        self.agents = self.env.agents


def _reset_ms(env: object, count: int = 200) -> float:
    start = time.perf_counter()
    for _ in range(count):
        env.reset()  # type: ignore[attr-defined]
    return (time.perf_counter() - start) / count * 1e3


def pogema_table() -> None:
    """POGEMA bare vs the adapter vs ShiftGrid (G = 30), if the pogema extra is installed."""
    try:
        from d2cbrl.env.pogema import PogemaEnv, require_pogema

        require_pogema()
    except ValueError as error:
        print(f"POGEMA: skipped ({error})")
        return
    envs: dict[tuple[str, int], Any] = {}
    for n in AGENT_COUNTS:
        envs["POGEMA, its PettingZoo API", n] = _BarePogema(n)
        envs["POGEMA through d2cbrl's adapter", n] = PogemaEnv(
            n_agents=n,
            view_size=9,
            height=POGEMA_SIZE,
            width=POGEMA_SIZE,
            density=POGEMA_DENSITY,
            max_steps=POGEMA_STEPS,
            shift_every=10**9,  # one layout: resets within it
        )
        envs["ShiftGrid G=30", n] = ShiftGrid(grid_size=30, n_agents=n, max_steps=POGEMA_STEPS)
    rngs = {key: np.random.default_rng(0) for key in envs}
    for key, env in envs.items():
        env.reset(seed=0)
        run_round(env, rngs[key], 300)
    samples: dict[tuple[str, int], list[tuple[float, float, float]]] = {k: [] for k in envs}
    for _ in range(ROUNDS):
        for key, env in envs.items():
            samples[key].append(run_round(env, rngs[key], STEPS_PER_ROUND // 2))
    resets = {key: _reset_ms(env, 50 if "API" in key[0] else 200) for key, env in envs.items()}
    mixed = {key: statistics.median(s[1] for s in samples[key]) for key in envs}
    full = {key: statistics.median(s[0] for s in samples[key]) for key in envs}
    print(
        f"POGEMA {POGEMA_SIZE}×{POGEMA_SIZE}, density {POGEMA_DENSITY}, 9×9 views, random "
        f"actions, episodes of ≤ {POGEMA_STEPS} steps"
    )
    print()
    print("| env | N agents | steps / s, all steps | steps / s, all N active | ms / reset |")
    print("|---|---:|---:|---:|---:|")
    for key in envs:
        name, n = key
        print(
            f"| {name} | {n} | {1 / mixed[key]:,.0f} | {1 / full[key]:,.0f} | {resets[key]:.2f} |"
        )
    print()
    print(
        f"| N agents | adapter ÷ bare POGEMA, steps/s (target ≥ {POGEMA_RATE_TARGET}) "
        f"| adapter ÷ ShiftGrid G=30, steps/s "
        f"| adapter reset within a layout (target ≤ {RESET_TARGET_MS} ms) |"
    )
    print("|---:|---:|---:|---:|")
    for n in AGENT_COUNTS:
        bare, adapter = ("POGEMA, its PettingZoo API", n), ("POGEMA through d2cbrl's adapter", n)
        ratio = mixed[bare] / mixed[adapter]  # seconds per step: bare ÷ adapter = rate ratio
        versus_grid = mixed["ShiftGrid G=30", n] / mixed[adapter]
        rate = "ok" if ratio >= POGEMA_RATE_TARGET else "BELOW TARGET"
        reset = "ok" if resets[adapter] <= RESET_TARGET_MS else "ABOVE TARGET"
        print(
            f"| {n} | {ratio:.2f} ({rate}) | {versus_grid:.2f} "
            f"| {resets[adapter]:.2f} ms ({reset}) |"
        )


if __name__ == "__main__":
    main()
