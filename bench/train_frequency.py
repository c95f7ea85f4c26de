"""What ``dqn.train_frequency`` buys in throughput and costs in success, on one quick setting.

The setting: the quick profile of Experiment 1 without coordinates (N = 2, G = 15, 150 episodes,
a shift every 30), D²CBRL-DQN, seeds 0 1 2. ``train_frequency = 1`` is Algorithm 1 (one
update per environment step); those runs are the committed ones in
``results/quick/exp1-nocoords`` (read, never retrained: their ``episodes.csv`` and the CPU
seconds the sweep recorded in its ``timings.csv``). Each other frequency ``k`` (an update at
every k-th step only) is trained here, one run at a time in this process (one torch thread),
into ``--out``; a run already finished there is read back with the CPU seconds this script
recorded beside it (``train_frequency_timings.json``).

Printed per frequency, mean ± std over the seeds (:func:`d2cbrl.metrics.mean_std`): the
run's success rate (:func:`d2cbrl.metrics.success_rate`, the paper's), the success rate over
the final layout (the same measure on the last :data:`FINAL_EPISODES` episodes), CPU seconds
per run and environment steps per CPU-second; then each frequency's ratio to frequency 1.

The committed runs were timed by a two-worker sweep at another time than the new ones: CPU
seconds are comparable across the two (each process's own CPU time, one torch thread), but
contention from other processes can still move them by ~10 %.

    python bench/train_frequency.py --out /tmp/train-frequency     # ~2 CPU-minutes per run
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from d2cbrl import metrics, train
from d2cbrl.catalog import experiment_runs
from d2cbrl.config import TrainConfig
from d2cbrl.episodes import Episodes
from d2cbrl.results import read_run
from d2cbrl.timings import read_timings

EXPERIMENT, PROFILE, ALGO, SEEDS = "exp1-nocoords", "quick", "d2cbrl", (0, 1, 2)
COMMITTED = Path(__file__).resolve().parents[1] / "results" / PROFILE / EXPERIMENT
FINAL_EPISODES = 30  # the last layout of the quick profile (shift_every = 30)
TIMINGS = "train_frequency_timings.json"


def base_configs() -> list[TrainConfig]:
    """The setting's D²CBRL-DQN configs, one per seed (train_frequency = 1)."""
    runs = experiment_runs(EXPERIMENT, PROFILE, SEEDS)
    return [run.config for run in runs if run.config.algo == ALGO]


def final_window(table: Episodes, episodes: int) -> dict[str, np.ndarray]:
    """The rows of the last ``episodes`` episodes, as columns."""
    keep = table["episode"] >= int(table["episode"].max()) + 1 - episodes
    return {name: column[keep] for name, column in table.items()}


def committed(config: TrainConfig) -> tuple[Episodes, float]:
    """A committed frequency-1 run: its episode table and the CPU seconds the sweep recorded."""
    run = read_run(COMMITTED / config.run_id())
    if run.config != config:
        raise ValueError(f"{run.path} holds another config than the catalog's {config.run_id()}")
    timings = read_timings(COMMITTED)
    row = timings[timings["run_id"] == config.run_id()]
    if len(row) != 1 or int(row["first_episode"].iloc[0]) != 0:
        raise ValueError(f"{COMMITTED}/timings.csv has no whole-run time of {config.run_id()}")
    return run.table, float(row["cpu_s"].iloc[0])


def trained(config: TrainConfig, out: Path) -> tuple[Episodes, float]:
    """A run of ``config`` trained into ``out`` (or read back from there) and its CPU seconds."""
    timings_path = out / TIMINGS
    timings = json.loads(timings_path.read_text()) if timings_path.exists() else {}
    run_dir = out / config.run_id()
    if (run_dir / "summary.json").exists() and config.run_id() in timings:
        return read_run(run_dir).table, float(timings[config.run_id()])
    start = time.process_time()
    train(config, out_dir=out, threads=1)
    cpu = time.process_time() - start
    timings[config.run_id()] = cpu
    out.mkdir(parents=True, exist_ok=True)
    timings_path.write_text(json.dumps(timings, indent=2, sort_keys=True) + "\n")
    return read_run(run_dir).table, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="folder of the new runs")
    parser.add_argument(
        "--frequencies", type=int, nargs="+", default=[4], help="frequencies to train (> 1)"
    )
    args = parser.parse_args()
    if any(k < 2 for k in args.frequencies):
        parser.error("--frequencies: the frequency-1 runs are the committed ones; give k >= 2")

    rows = {}
    for frequency in [1, *args.frequencies]:
        success, final, cpu, rate = [], [], [], []
        for base in base_configs():
            if frequency == 1:
                table, seconds = committed(base)
            else:
                config = base.replace(**{"dqn.train_frequency": frequency})
                table, seconds = trained(config, args.out)
                print(f"train_frequency {frequency}, seed {config.seed}: {seconds:.0f} CPU-s")
            success.append(metrics.success_rate(table))
            final.append(metrics.success_rate(final_window(table, FINAL_EPISODES)))
            cpu.append(seconds)
            rate.append(metrics.total_steps(table) / seconds)
        rows[frequency] = (success, final, cpu, rate)

    print(
        f"\n{EXPERIMENT}, {PROFILE} profile, {ALGO}, seeds {' '.join(map(str, SEEDS))}; "
        f"mean ± std over seeds; final layout = last {FINAL_EPISODES} episodes\n"
    )
    print(
        "| train_frequency | success (%) | final-layout success (%) | CPU-s per run "
        "| env-steps / CPU-s | CPU-s vs 1 | env-steps / CPU-s vs 1 |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|")
    reference_cpu, reference_rate = np.mean(rows[1][2]), np.mean(rows[1][3])
    for frequency, (success, final, cpu, rate) in rows.items():
        s, f, c, r = (metrics.mean_std(values) for values in (success, final, cpu, rate))
        print(
            f"| {frequency} | {100 * s[0]:.1f} ± {100 * s[1]:.1f} | {100 * f[0]:.1f} ± "
            f"{100 * f[1]:.1f} | {c[0]:.0f} ± {c[1]:.0f} | {r[0]:.0f} ± {r[1]:.0f} "
            f"| {c[0] / reference_cpu:.2f}× | {r[0] / reference_rate:.2f}× |"
        )


if __name__ == "__main__":
    main()
