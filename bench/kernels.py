"""What pinning torch's CPU kernels costs: training throughput, pinned AVX2 vs this CPU's own.

The kernels are chosen once per process, before torch runs (``d2cbrl.kernels``), so each
measurement is a fresh Python process: one D²CBRL-DQN run of ``--episodes`` episodes of the
paper's setting (G = 30, F = 9, 20 obstacles, 500-step horizon) with ``learning_starts`` lowered
to 64 so that every step makes an update, as in a long run — once with the pinned kernels, once
with ``native_kernels=True`` in a process started without the pinning variables, alternating
``--repeats`` times so that a drift of the machine's load hits both alike.

Printed per team size N: agent-steps per CPU-second of each (the process's CPU time: on a
shared machine wall time counts other processes too), the ratio native / pinned, the
instruction set each ran, and whether both made the same episode rows (they do wherever the
native kernels are AVX2's; on an AVX-512 CPU they part after a few dozen episodes, and the
ratio is what the wider kernels would buy).

    python bench/kernels.py             # ~4 minutes on 2 cores
    python bench/kernels.py --quick     # ~1 minute
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

from d2cbrl import kernels

_CHILD = r"""
import hashlib, json, sys, time
spec = json.loads(sys.argv[1])
from d2cbrl import TrainConfig, train
config = TrainConfig().replace(**spec)
start = time.process_time()
result = train(config, threads=1)
cpu = time.process_time() - start
import torch
rows = json.dumps(result.episodes, sort_keys=True).encode()
print(json.dumps({
    "cpu_s": cpu,
    "agent_steps": sum(int(r["length"]) for r in result.episodes),
    "capability": torch.backends.cpu.get_cpu_capability(),
    "rows_sha": hashlib.sha256(rows).hexdigest(),
}))
"""


def measure(n_agents: int, episodes: int, native: bool) -> dict:
    """One run in a fresh process; its CPU seconds, agent-steps, kernels and rows' hash."""
    spec = {
        "algo": "d2cbrl",
        "episodes": episodes,
        "seed": 0,
        "native_kernels": native,
        "env.n_agents": n_agents,
        "dqn.learning_starts": 64,
    }
    env = {k: v for k, v in os.environ.items() if k not in kernels.PINNED}
    env.update(kernels.environment(native))
    env["OMP_NUM_THREADS"] = "1"
    done = subprocess.run(
        [sys.executable, "-c", _CHILD, json.dumps(spec)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer episodes and repeats")
    parser.add_argument("--repeats", type=int, default=None)
    args = parser.parse_args()
    episodes = 2 if args.quick else 4
    repeats = args.repeats or (1 if args.quick else 2)
    print(f"{episodes} episodes per run, {repeats} alternating repeats, one torch thread\n")
    print("| N | pinned (agent-steps / CPU-s) | native | native / pinned | kernels | same rows |")
    print("|---|---|---|---|---|---|")
    for n_agents in (2, 8):
        rates: dict[bool, list[float]] = {False: [], True: []}
        shas: dict[bool, set[str]] = {False: set(), True: set()}
        caps: dict[bool, str] = {}
        for _ in range(repeats):
            for native in (False, True):
                m = measure(n_agents, episodes, native)
                rates[native].append(m["agent_steps"] / m["cpu_s"])
                shas[native].add(m["rows_sha"])
                caps[native] = m["capability"]
        pinned, native_rate = (sum(rates[k]) / len(rates[k]) for k in (False, True))
        same = "yes" if shas[False] == shas[True] and len(shas[False]) == 1 else "no"
        print(
            f"| {n_agents} | {pinned:.0f} | {native_rate:.0f} | {native_rate / pinned:.2f}× | "
            f"{caps[False]} / {caps[True]} | {same} |"
        )


if __name__ == "__main__":
    main()
