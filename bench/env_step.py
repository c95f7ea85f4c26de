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
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from d2cbrl.env import ShiftGrid

AGENT_COUNTS = (2, 8)
GRID_SIZES = (10, 30)
MAX_STEPS = 50
ROUNDS = 7
STEPS_PER_ROUND = 3000
RATIO_TARGET = 1.2


def run_round(env: ShiftGrid, rng: np.random.Generator, steps: int) -> tuple[float, float, float]:
    """Seconds per step: with all agents active, over all steps, and for the whole loop."""
    full_time, full_steps, all_time = 0.0, 0, 0.0
    loop_start = time.perf_counter()
    for _ in range(steps):
        if not env.agents:
            env.reset()
        all_active = len(env.agents) == env.n_agents
        actions = dict(zip(env.agents, rng.integers(4, size=len(env.agents)).tolist(), strict=True))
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


if __name__ == "__main__":
    main()
