"""``d2cbrl sweep``: run the paper's experiments (or list them).

::

    d2cbrl sweep --list                                    # experiments, runs per profile
    d2cbrl sweep exp1-coords --profile quick --workers 2   # Table I / Fig. 3 in minutes
    d2cbrl sweep exp3 --executor ray --address auto        # Fig. 6 on a Ray cluster
    d2cbrl sweep exp1-coords --list --profile quick        # its runs and their status

Rerunning an interrupted command continues it: finished runs are skipped, the others resume
from their last checkpoint.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from d2cbrl.experiments.grids import EXPERIMENTS, PROFILES, Run, experiment_runs

if TYPE_CHECKING:  # imported when a sweep runs: it pulls in torch
    from d2cbrl.experiments.sweep import RunOutcome, SweepResult

EXECUTORS = ("local", "ray", "serial")
DEFAULT_CHECKPOINT_EVERY = 25


def _int_at_least(minimum: int) -> Any:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer ≥ {minimum}, got {text!r}")
        return value

    return parse


def register(sub: Any) -> None:
    """Add ``d2cbrl sweep`` to the ``d2cbrl`` parser's subcommands."""
    names = ", ".join(EXPERIMENTS)
    parser = sub.add_parser(
        "sweep",
        help="run an experiment of the paper: a grid of training runs (or --list them)",
        description="Run every run of the named experiments into <out>/<experiment>/<run_id>/ "
        "(plus <out>/<experiment>/sweep.json). Finished runs are skipped and unfinished ones "
        "resume from their last checkpoint, so rerunning an interrupted command continues it. "
        f"Experiments: {names}.",
    )
    parser.add_argument(
        "experiments",
        nargs="*",
        metavar="EXPERIMENT",
        help=f"one or more of {names}, or 'all'",
    )
    parser.add_argument(
        "--profile",
        choices=PROFILES,
        default="paper",
        help="paper: the paper's sizes; quick: minutes on a laptop; smoke: seconds "
        "(default: paper)",
    )
    parser.add_argument(
        "--seeds",
        type=_int_at_least(0),
        nargs="+",
        default=None,
        metavar="S",
        help="run these seeds instead of the profile's 0 … k−1",
    )
    parser.add_argument(
        "--out", type=Path, default=Path("results"), help="results folder (default: results)"
    )
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="local: worker processes on this machine; ray: a Ray cluster "
        "(pip install 'd2cbrl[ray]'); serial: in this process (default: local)",
    )
    parser.add_argument(
        "--workers",
        type=_int_at_least(1),
        default=None,
        metavar="N",
        help=f"local worker processes, one torch thread each (default: {os.cpu_count()}, "
        "the number of CPUs)",
    )
    parser.add_argument(
        "--address", default=None, help="Ray cluster address, e.g. 'auto' (--executor ray)"
    )
    parser.add_argument(
        "--checkpoint-every",
        type=_int_at_least(0),
        default=DEFAULT_CHECKPOINT_EVERY,
        metavar="K",
        help="checkpoint each run every K episodes, 0: never (default: "
        f"{DEFAULT_CHECKPOINT_EVERY})",
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.add_argument(
        "--list",
        action="store_true",
        help="list the experiments (with names: their runs and status in --out) and exit",
    )
    parser.set_defaults(handler=_handle)


# -- handler -------------------------------------------------------------------------------


def _experiment_names(args: argparse.Namespace, parser: argparse.ArgumentParser) -> list[str]:
    names: list[str] = []
    for name in args.experiments:
        if name == "all":
            names.extend(EXPERIMENTS)
        elif name in EXPERIMENTS:
            names.append(name)
        else:
            parser.error(
                f"unknown experiment {name!r}; choose from: {', '.join(EXPERIMENTS)}, all "
                "(d2cbrl sweep --list describes them)"
            )
    return list(dict.fromkeys(names))


def _check_executor_flags(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    if args.address is not None and args.executor != "ray":
        parser.error("--address applies to --executor ray only")
    if args.workers is not None and args.executor != "local":
        parser.error("--workers applies to --executor local only")


def _make_executor(args: argparse.Namespace, parser: argparse.ArgumentParser) -> Any:
    from d2cbrl.experiments import executors

    if args.executor == "serial":
        return executors.SerialExecutor()
    if args.executor == "local":
        return executors.LocalExecutor(args.workers)
    try:
        return executors.RayExecutor(address=args.address)
    except ImportError as error:
        parser.error(f"--executor ray: {error}")


def _handle(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """``d2cbrl sweep``: validate every flag, then list or run."""
    names = _experiment_names(args, parser)
    _check_executor_flags(args, parser)
    if args.list and not names:
        print(_experiments_table())
        return 0
    if not names:
        parser.error(
            f"name an experiment ({', '.join(EXPERIMENTS)}, all) or give --list to see them"
        )
    try:
        runs = [run for name in names for run in experiment_runs(name, args.profile, args.seeds)]
    except ValueError as error:
        parser.error(str(error))
    if args.list:
        print(_runs_table(runs, args.out, args.profile))
        return 0
    executor = _make_executor(args, parser)
    from d2cbrl.experiments.sweep import run_sweep

    start = time.perf_counter()
    try:
        result = run_sweep(
            runs,
            args.out,
            executor=executor,
            checkpoint_every=args.checkpoint_every or None,
            progress=not args.no_progress,
        )
    except KeyboardInterrupt:
        print("\ninterrupted: rerun the same command to continue where it stopped")
        return 130
    except ValueError as error:  # e.g. the folder holds another profile of the experiment
        parser.error(str(error))
    print(_report(result, time.perf_counter() - start))
    return 0 if result.ok else 1


# -- output --------------------------------------------------------------------------------


def _experiments_table() -> str:
    rows = [["experiment", *(f"runs ({p})" for p in PROFILES), "reproduces", "what"]]
    for name, experiment in EXPERIMENTS.items():
        rows.append(
            [
                name,
                *(str(experiment.n_runs(p)) for p in PROFILES),
                " ".join(experiment.artefacts),
                experiment.description,
            ]
        )
    return _table(rows)


def _table(rows: Sequence[Sequence[str]]) -> str:
    widths = [max(len(row[c]) for row in rows) for c in range(len(rows[0]) - 1)]
    return "\n".join(
        "  ".join([*(cell.ljust(w) for cell, w in zip(row[:-1], widths, strict=False)), row[-1]])
        for row in rows
    )


def _run_status(run_dir: Path) -> str:
    if (run_dir / "summary.json").exists():
        return "finished"
    if (run_dir / "error.txt").exists():
        return "failed (see error.txt)"
    if (run_dir / "checkpoint.pt").exists():
        return "started (checkpoint)"
    if (run_dir / "config.json").exists():
        return "started"
    return "not started"


def _runs_table(runs: Sequence[Run], out: Path, profile: str) -> str:
    lines = []
    for name in dict.fromkeys(run.experiment for run in runs):
        group = [run for run in runs if run.experiment == name]
        lines.append(f"{name} ({profile} profile, {len(group)} runs) in {out / name}")
        rows = [["  run_id", "seed", "status", "setting"]]
        rows += [
            [f"  {run.run_id}", str(run.seed), _run_status(out / name / run.run_id), run.setting]
            for run in group
        ]
        lines.append(_table(rows))
    return "\n".join(lines)


def _mean_std(values: Sequence[float | None]) -> str:
    present = [v for v in values if v is not None and math.isfinite(v)]
    if not present:
        return "n/a"
    from d2cbrl.metrics import mean_std

    mean, std = mean_std(present)
    return f"{mean:.2f} ± {std:.2f}"


def _report(result: SweepResult, seconds: float) -> str:
    """Where the results went, the run counts, one line per setting, the failures."""
    lines = [f"results: {path}" for path in result.experiment_dirs()]
    counts = {s: len(result.with_status(s)) for s in ("finished", "skipped", "failed")}
    lines.append(
        f"{len(result.outcomes)} runs in {seconds:.0f} s: {counts['finished']} trained, "
        f"{counts['skipped']} had finished before, {counts['failed']} failed"
    )
    for group in result.groups():
        done: list[RunOutcome] = [o for o in group.outcomes if o.summary is not None]
        if not done:
            continue
        setting = " ".join(f"{k}={v}" for k, v in group.label.items())

        def metric(key: str, outcomes: list[RunOutcome] = done) -> str:
            return _mean_std([o.summary[key] for o in outcomes if o.summary is not None])

        lines.append(
            f"  {group.experiment}  {setting}: {len(done)}/{len(group.outcomes)} seeds  "
            f"success {metric('success_rate')}  reward {metric('average_reward')}  "
            f"stored cases {metric('stored_cases')}"
        )
    for outcome in result.failed:
        run = outcome.run
        lines.append(
            f"FAILED {run.experiment}/{run.run_id} ({run.setting} seed={run.seed}): "
            f"{outcome.error}  [{outcome.run_dir / 'error.txt'}]"
        )
    if result.failed:
        lines.append("fix the cause and rerun the same command: finished runs are skipped")
    return "\n".join(lines)
