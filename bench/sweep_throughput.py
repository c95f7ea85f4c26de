"""Sweep throughput of the whole machine: one run per process vs K runs per process.

A sweep of N = 2 paper-size runs (Experiment 1 without coordinates: G = 30, F = 9,
20 obstacles, the 500-step horizon; the three learners, seeds 0, 1, …) on two worker
processes, one torch thread each, as ``d2cbrl sweep --workers 2`` runs it:

* **today** — each process trains its runs one after the other (``train``; what
  ``--runs-per-process 1`` does);
* **K runs per process** — each process trains its runs K at a time in lockstep with one
  pooled update of all their agents (``train_many``, ``--runs-per-process K``).

Every variant trains the same runs (``--runs`` per process, each ``--episodes`` long, with
``learning_starts`` lowered to 64 so that every step makes an update, as in the long run).
Printed: agent-steps per second of the machine (all processes' agent-steps over the wall time
of the slowest), the ratio to today's, and the wall time of each paper experiment predicted
from that rate and the agent-steps of real runs: the committed paper-profile runs in
``results/paper`` where there are some (mean agent-steps per run of each learner), else the
horizon bound N × episodes × max_steps (marked ≤).

    python bench/sweep_throughput.py             # ~6 minutes on 2 cores
    python bench/sweep_throughput.py --quick     # ~2 minutes
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _configs(runs: int, episodes: int, first_seed: int) -> list:
    """``runs`` paper-profile runs of exp1-nocoords (learners cycling, seeds from
    ``first_seed``), shortened to ``episodes`` and updating from step 64 on."""
    from d2cbrl.experiments import experiment_configs

    seeds = range(first_seed, first_seed + -(-runs // 3))
    configs = experiment_configs("exp1-nocoords", "paper", seeds=list(seeds))[:runs]
    return [c.replace(episodes=episodes, **{"dqn.learning_starts": 64}) for c in configs]


def _work(job: tuple[int, int, int, int]) -> tuple[int, float]:
    """In a worker: train the job's runs; (agent-steps, wall seconds)."""
    per_process, runs, episodes, first_seed = job
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    from d2cbrl.lockstep import train_many
    from d2cbrl.training import train

    torch.set_num_threads(1)
    configs = _configs(runs, episodes, first_seed)
    start = time.perf_counter()
    if per_process == 0:  # today: one run after the other
        results = [train(config) for config in configs]
    else:
        results = [r for r in train_many(configs, concurrent=per_process) if r is not None]
    seconds = time.perf_counter() - start
    return sum(int(row["length"]) for r in results for row in r.episodes), seconds


def machine_rate(per_process: int, processes: int, runs: int, episodes: int) -> float:
    """Agent-steps per second of ``processes`` workers, each training ``runs`` runs
    (``per_process`` 0: one at a time with ``train``; K: ``train_many`` K at a time)."""
    jobs = [(per_process, runs, episodes, 1000 * p) for p in range(processes)]
    context = multiprocessing.get_context("spawn")
    with context.Pool(processes) as pool:
        done = pool.map(_work, jobs)
    return sum(steps for steps, _ in done) / max(seconds for _, seconds in done)


def _agent_steps_per_run(experiment: str) -> dict[str, float]:
    """Mean agent-steps of a finished paper-profile run of ``experiment``, per learner."""
    from d2cbrl import results

    folder = ROOT / "results" / "paper" / experiment
    if not folder.is_dir():
        return {}
    rows = results.load(folder)  # finished runs: one row per episode and agent
    if rows.empty:
        return {}
    per_run = rows.groupby(["algo", "run_id"])["length"].sum()
    return per_run.groupby(level="algo").mean().to_dict()


def predicted_hours(rate: float) -> list[tuple[str, int, str, str]]:
    """(experiment, runs, how the agent-steps were counted, hours at ``rate``) per paper
    experiment."""
    from d2cbrl.experiments import experiment_configs

    rows = []
    measured = {name: _agent_steps_per_run(name) for name in ("exp1-coords", "exp1-nocoords")}
    measured["exp2"] = measured["exp1-nocoords"]  # same environment, 500 episodes, N = 2
    for name in ("exp1-coords", "exp1-nocoords", "exp2", "exp3"):
        configs = experiment_configs(name, "paper")
        total, bound = 0.0, False
        for config in configs:
            per_run = measured.get(name, {}).get(config.algo)
            if per_run is None:
                env = config.env
                per_run, bound = env.n_agents * config.episodes * env.max_steps, True
            total += per_run
        basis = "horizon bound" if bound else "committed paper runs"
        hours = total / rate / 3600
        rows.append((name, len(configs), basis, f"{'≤ ' if bound else ''}{hours:,.1f}"))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer runs and episodes")
    parser.add_argument("--runs", type=int, default=None, help="runs per process (default 8)")
    args = parser.parse_args()
    runs = args.runs or (4 if args.quick else 8)
    episodes = 1 if args.quick else 2
    sizes = [k for k in (1, 4, 8) if k <= runs]
    import torch

    print(
        f"torch {torch.__version__}; 2 processes × 1 thread; exp1-nocoords paper runs "
        f"(N=2, G=30, F=9, ≤500 steps), {runs} runs per process, {episodes} episodes each\n"
    )
    print("| sweep | machine agent-steps/s | vs today |")
    print("|---|---:|---:|")
    today = machine_rate(0, 2, runs, episodes)
    print(f"| today: 2 processes, one run at a time | {today:,.0f} | 1.00× |", flush=True)
    best = today
    for k in sizes:
        rate = machine_rate(k, 2, runs, episodes)
        best = max(best, rate)
        print(f"| 2 processes × {k} runs in lockstep | {rate:,.0f} | {rate / today:.2f}× |")
    print("\n| experiment (paper profile) | runs | agent-steps from | hours today | hours best |")
    print("|---|---:|---|---:|---:|")
    for (name, count, basis, now), (*_, fast) in zip(
        predicted_hours(today), predicted_hours(best), strict=True
    ):
        print(f"| {name} | {count} | {basis} | {now} | {fast} |")


if __name__ == "__main__":
    main()
