"""``d2cbrl sweep``: run the paper's experiments (or list them).

::

    d2cbrl sweep --list                                    # experiments, runs per profile
    d2cbrl sweep --list --profile quick                    # every run of every experiment
    d2cbrl sweep exp1-coords --profile quick --workers 2   # Table I / Fig. 3 in minutes
    d2cbrl sweep exp3 --executor ray --address auto        # Fig. 6 on a Ray cluster
    d2cbrl sweep exp1-coords --list --profile quick        # its runs and their status
    d2cbrl sweep exp3 --seeds 0 --where env.n_agents=2    # a slice of a grid: N = 2 only

Rerunning an interrupted command continues it: finished runs are skipped, the others resume
from their last checkpoint. Every error is ``d2cbrl sweep: error: …`` with exit status 2,
before anything is written; a run that fails makes the exit status 1; an interrupt (Ctrl-C:
130, SIGTERM: 143) stops every worker and says what a rerun will do.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import shlex
import signal
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from d2cbrl.catalog import (
    ALL_EXPERIMENTS,
    PAPER_EXPERIMENTS,
    PROFILES,
    RunSpec,
    experiment_runs,
)
from d2cbrl.config import TrainConfig
from d2cbrl.experiments.outcomes import RunOutcome, SweepResult

EXECUTORS = ("local", "ray", "serial")
DEFAULT_CHECKPOINT_EVERY = 25
DEFAULT_RAY_TIMEOUT = 30.0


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


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected seconds > 0, got {text!r}")
    return value


def _condition(text: str) -> tuple[str, str]:
    field, sep, value = text.partition("=")
    if not sep or not field or not value:
        raise argparse.ArgumentTypeError(f"expected FIELD=VALUE, got {text!r}")
    return field, value


def register(sub: Any) -> None:
    """Add ``d2cbrl sweep`` to the ``d2cbrl`` parser's subcommands."""
    names = ", ".join(ALL_EXPERIMENTS)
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
        default=None,
        help="paper: the paper's sizes; quick: minutes on a laptop; smoke: seconds "
        "(default: paper). With --list and no experiment: list every run of this profile",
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
        "--where",
        type=_condition,
        action="append",
        default=None,
        metavar="FIELD=VALUE",
        help="only the runs whose config field FIELD (dotted, as --list shows it) is VALUE, "
        "e.g. --where env.n_agents=2; repeat to require several (a slice of a grid, for one "
        "machine or session of many)",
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
        "--address",
        default=None,
        help="Ray cluster to run on (--executor ray): HOST:PORT of its head node, or 'auto' "
        "for the one `ray start` started here (default: start a Ray for this sweep only)",
    )
    parser.add_argument(
        "--ray-timeout",
        type=_positive_seconds,
        default=None,
        metavar="SECONDS",
        help="give up connecting to Ray after this long, before anything is written "
        f"(--executor ray; default: {DEFAULT_RAY_TIMEOUT:g})",
    )
    parser.add_argument(
        "--runs-per-process",
        type=_int_at_least(1),
        default=1,
        metavar="K",
        help="train K runs at a time in each worker, in lockstep with one batched update of "
        "all their agents (results byte-identical to K=1; default: 1)",
    )
    parser.add_argument(
        "--checkpoint-every",
        type=_int_at_least(0),
        default=DEFAULT_CHECKPOINT_EVERY,
        metavar="K",
        help="checkpoint each run every K episodes, 0: never (default: "
        f"{DEFAULT_CHECKPOINT_EVERY})",
    )
    parser.add_argument(
        "--tensorboard",
        type=Path,
        default=None,
        metavar="DIR",
        help="also write per-agent and team scalars of every episode of every run trained to "
        "DIR/<experiment>/<run_id>/ for TensorBoard (pip install 'd2cbrl[tensorboard]')",
    )
    parser.add_argument(
        "--no-progress",
        action="store_true",
        help="hide the progress (a bar over the episodes of all runs on a terminal, a line "
        "every 30 s otherwise) and the line per finished run",
    )
    parser.add_argument(
        "--native-kernels",
        action="store_true",
        help="run each CPU's own torch kernels instead of the AVX2 ones pinned on every CPU "
        "(faster on AVX-512, but bytes that differ across machines; enters every run id)",
    )
    parser.add_argument(
        "--allow-dirty",
        action="store_true",
        help="run the paper profile from a source tree that differs from its git commit (each "
        "run records the commit with '+dirty' and the SHA-256 of the diff)",
    )
    parser.add_argument(
        "--list",
        action="store_true",
        help="list the experiments (with names or --profile: every run, its varying config "
        "fields and its status in --out) and exit",
    )

    def handler(args: argparse.Namespace, _main_parser: argparse.ArgumentParser) -> int:
        return _handle(args, parser)  # errors read "d2cbrl sweep: error: …"

    parser.set_defaults(handler=handler)


# -- handler -------------------------------------------------------------------------------


def _experiment_names(args: argparse.Namespace, parser: argparse.ArgumentParser) -> list[str]:
    names: list[str] = []
    for name in args.experiments:
        if name == "all":
            names.extend(PAPER_EXPERIMENTS)
        elif name in ALL_EXPERIMENTS:
            names.append(name)
        else:
            parser.error(
                f"unknown experiment {name!r}; choose from: {', '.join(ALL_EXPERIMENTS)}, all "
                "(the paper's four; d2cbrl sweep --list describes them)"
            )
    return list(dict.fromkeys(names))


def _check_executor_flags(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    if args.address is not None and args.executor != "ray":
        parser.error("--address applies to --executor ray only")
    if args.ray_timeout is not None and args.executor != "ray":
        parser.error("--ray-timeout applies to --executor ray only")
    if args.workers is not None and args.executor != "local":
        parser.error("--workers applies to --executor local only")


def require_clean_source(parser: argparse.ArgumentParser, why: str) -> None:
    """Refuse (``parser.error``) a source tree whose tracked files differ from its commit:
    ``why`` says what must be traceable to committed code. ``--allow-dirty`` skips this."""
    from d2cbrl.provenance import source_commit

    commit = source_commit()
    if commit is not None and commit.endswith("+dirty"):
        parser.error(
            f"the d2cbrl source differs from its commit {commit.removesuffix('+dirty')[:12]} "
            f"(git status), and {why}, which must be traceable to committed code: commit "
            "first, or give --allow-dirty (the run then records the diff's SHA-256)"
        )


def paper_profile_experiment(config: TrainConfig) -> str | None:
    """The experiment whose paper profile holds ``config`` (at any seed), else None."""
    key = config.replace(seed=0, native_kernels=False).run_id()
    for name, experiment in ALL_EXPERIMENTS.items():
        if any(run.config.replace(seed=0).run_id() == key for run in experiment.runs("paper", [0])):
            return name
    return None


def _make_executor(args: argparse.Namespace, parser: argparse.ArgumentParser) -> Any:
    from d2cbrl import kernels
    from d2cbrl.experiments import executors

    environ = kernels.environment(args.native_kernels)
    if args.executor == "serial":
        return executors.SerialExecutor()
    if args.executor == "local":
        return executors.LocalExecutor(args.workers, environ=environ)
    timeout = DEFAULT_RAY_TIMEOUT if args.ray_timeout is None else args.ray_timeout
    try:
        return executors.RayExecutor(address=args.address, timeout=timeout, environ=environ)
    except (ImportError, ValueError) as error:
        parser.error(f"--executor ray: {error}")


class _Stopped(KeyboardInterrupt):
    """SIGTERM, turned into an interrupt so that the executors stop their workers."""


_terminated: list[int] = []  # SIGTERMs received (Ray re-raises interrupts as its own)


def _raise_stopped(signum: int, frame: Any) -> None:
    _terminated.append(signum)
    raise _Stopped(signal.Signals(signum).name)


def _handle(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """``d2cbrl sweep``: validate every flag, then list or run."""
    names = _experiment_names(args, parser)
    _check_executor_flags(args, parser)
    profile = args.profile or "paper"
    if args.list and not names:
        if args.profile is None:
            print(_experiments_table())
            return 0
        names = list(PAPER_EXPERIMENTS)
    if not names:
        parser.error(
            f"name an experiment ({', '.join(ALL_EXPERIMENTS)}, all) or give --list to see them"
        )
    try:
        runs = [run for name in names for run in experiment_runs(name, profile, args.seeds)]
    except ValueError as error:
        parser.error(str(error))
    if args.native_kernels:
        runs = [dataclasses.replace(r, config=r.config.replace(native_kernels=True)) for r in runs]
    if args.where:
        runs = _runs_where(runs, args.where, parser)
    if args.list:
        print(_runs_table(runs, args.out, profile))
        return 0
    if args.tensorboard is not None:
        from d2cbrl.monitor import require_tensorboard

        try:
            require_tensorboard()
        except ImportError as error:
            parser.error(str(error))
    executor = _make_executor(args, parser)
    if profile == "paper" and not args.allow_dirty:
        require_clean_source(parser, "the runs are of the paper profile")
    from d2cbrl.experiments.sweep import run_sweep

    start = time.perf_counter()
    _terminated.clear()
    previous = signal.signal(signal.SIGTERM, _raise_stopped)
    try:
        result = run_sweep(
            runs,
            args.out,
            executor=executor,
            checkpoint_every=args.checkpoint_every or None,
            progress=not args.no_progress,
            runs_per_process=args.runs_per_process,
            tensorboard=args.tensorboard,
        )
    except KeyboardInterrupt as interrupt:
        stopped = isinstance(interrupt, _Stopped) or bool(_terminated)
        print("\n" + _interrupted(runs, args, executor, "SIGTERM" if stopped else "Ctrl-C"))
        return 143 if stopped else 130
    except ConnectionError as error:  # Ray unreachable: checked before anything is written
        parser.error(f"--executor {args.executor}: {error}")
    except (ValueError, OSError) as error:  # e.g. another profile in the folder, no permission
        parser.error(str(error))
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(_report(result, time.perf_counter() - start))
    return 0 if result.ok else 1


def _rerun_command(args: argparse.Namespace) -> str:
    """The command line that continues this sweep."""
    words = ["d2cbrl", "sweep", *args.experiments, "--profile", args.profile or "paper"]
    if args.seeds is not None:
        words += ["--seeds", *map(str, args.seeds)]
    for field, value in args.where or ():
        words += ["--where", f"{field}={value}"]
    words += ["--out", str(args.out), "--executor", args.executor]
    if args.workers is not None:
        words += ["--workers", str(args.workers)]
    if args.address is not None:
        words += ["--address", args.address]
    if args.ray_timeout is not None:
        words += ["--ray-timeout", f"{args.ray_timeout:g}"]
    if args.runs_per_process != 1:
        words += ["--runs-per-process", str(args.runs_per_process)]
    if args.checkpoint_every != DEFAULT_CHECKPOINT_EVERY:
        words += ["--checkpoint-every", str(args.checkpoint_every)]
    if args.tensorboard is not None:
        words += ["--tensorboard", str(args.tensorboard)]
    if args.native_kernels:
        words.append("--native-kernels")
    if args.allow_dirty:
        words.append("--allow-dirty")
    if args.no_progress:
        words.append("--no-progress")
    return shlex.join(words)


def _interrupted(runs: Sequence[RunSpec], args: argparse.Namespace, executor: Any, how: str) -> str:
    """What an interrupt left behind, read from the run folders, and what a rerun will do."""
    rerun = _rerun_command(args)
    if not getattr(executor, "connected", True):
        return (
            f"interrupted ({how}) while connecting to {executor.describe()}: nothing was "
            f"written. To start the sweep: {rerun}"
        )
    status = [_run_status(args.out / run.experiment / run.run_id) for run in runs]
    finished = status.count("finished")
    resumable = status.count("started (checkpoint)")
    restart = len(runs) - finished - resumable - status.count("not started")
    parts = [f"interrupted ({how}): {finished} of {len(runs)} runs finished"]
    if resumable:
        parts.append(f"{resumable} will resume from their last checkpoint")
    if restart:
        parts.append(f"{restart} had no checkpoint yet and will start again")
    if status.count("not started"):
        parts.append(f"{status.count('not started')} not started")
    lines = ["; ".join(parts) + "."]
    cancelled = getattr(executor, "cancelled", 0)
    if cancelled:
        lines.append(
            f"Cancelled {cancelled} Ray tasks (their workers are killed; a rerun waits for any "
            "worker still writing its run folder)."
        )
    if finished == len(runs):
        lines.append("Nothing is left to run.")
    else:
        lines.append(f"To continue: {rerun}")
    return "\n".join(lines)


# -- output --------------------------------------------------------------------------------


def _experiments_table() -> str:
    rows = [["experiment", *(f"runs ({p})" for p in PROFILES), "reproduces", "what"]]
    for name, experiment in ALL_EXPERIMENTS.items():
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


def _flat(config: TrainConfig) -> dict[str, Any]:
    """The config as dotted field → value (``env.grid_size``: 15)."""
    flat: dict[str, Any] = {}

    def walk(tree: dict[str, Any], prefix: str) -> None:
        for key, value in tree.items():
            if isinstance(value, dict):
                walk(value, f"{prefix}{key}.")
            else:
                flat[prefix + key] = value

    walk(config.to_dict(), "")
    return flat


def _show(value: Any) -> str:
    return repr(round(value, 6)) if isinstance(value, float) else str(value)


def _matches(value: Any, asked: str) -> bool:
    """Whether a config value is the ``--where`` value asked for: as ``--list`` prints it, a
    boolean in any case (``sharing=true``) and a number by value (``cbr.delta_zero=0.30``)."""
    if isinstance(value, bool):
        return asked.strip().lower() == str(value).lower()
    if isinstance(value, int | float):
        try:
            return float(asked) == round(float(value), 6)
        except ValueError:
            return False
    return _show(value) == asked


def _runs_where(
    runs: Sequence[RunSpec], where: Sequence[tuple[str, str]], parser: argparse.ArgumentParser
) -> list[RunSpec]:
    """The runs whose every ``--where`` field has the given value (:func:`_matches`); an
    unknown field, or a slice with no run, is an error naming it."""
    known = _flat(TrainConfig())
    for field, _ in where:
        if field not in known:
            parser.error(
                f"--where {field}=…: no config field {field!r}; the fields are dotted as "
                "--list shows them, e.g. env.n_agents, cbr.delta_zero, sharing"
            )
    flats = [_flat(run.config) for run in runs]
    kept = [
        run
        for run, flat in zip(runs, flats, strict=True)
        if all(_matches(flat[field], value) for field, value in where)
    ]
    if not kept:
        asked = " ".join(f"{field}={value}" for field, value in where)
        seen = {field: sorted({_show(flat[field]) for flat in flats}) for field, _ in where}
        values = "; ".join(f"{field} ∈ {{{', '.join(v)}}}" for field, v in seen.items())
        parser.error(f"--where {asked}: no run of these experiments matches ({values})")
    return kept


def _runs_table(runs: Sequence[RunSpec], out: Path, profile: str) -> str:
    """Per experiment: the profile's overrides, then one line per run with what varies."""
    defaults = _flat(TrainConfig())
    lines = []
    for name in dict.fromkeys(run.experiment for run in runs):
        experiment = ALL_EXPERIMENTS[name]
        group = [run for run in runs if run.experiment == name]
        flats = [_flat(run.config) for run in group]
        differ = {f for f in defaults if f != "seed" and len({repr(c[f]) for c in flats}) > 1}
        axes = [f for axis in experiment.axes for f in axis.fields if f in differ]
        varying = axes + [f for f in defaults if f in differ and f not in axes]
        overrides = experiment.scale(profile).overrides
        seeds = " ".join(str(s) for s in dict.fromkeys(run.seed for run in group))
        lines.append(
            f"{name} ({profile} profile, {len(group)} runs, seeds {seeds}) in {out / name}"
        )
        lines.append(
            "  every run: "
            + " ".join(f"{f}={_show(v)}" for f, v in overrides.items() if f not in differ)
            + "  (all else: the paper's defaults)"
        )
        rows = [["  run_id", "seed", "status", *varying]]
        rows += [
            [
                f"  {run.run_id}",
                str(run.seed),
                _run_status(out / name / run.run_id),
                *(_show(flat[f]) for f in varying),
            ]
            for run, flat in zip(group, flats, strict=True)
        ]
        lines.append(_table(rows))
    return "\n".join(lines)


def _mean_std(values: Sequence[float | None]) -> str:
    present = [v for v in values if v is not None and math.isfinite(v)]
    if not present:
        return "n/a"
    from d2cbrl.metrics import mean_std

    mean, std = mean_std(present)
    return f"{mean:.2f}" if len(present) == 1 else f"{mean:.2f} ± {std:.2f}"  # 1 seed: no spread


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
        error_file = outcome.run_dir / "error.txt"
        where = f"  [{error_file}]" if error_file.exists() else ""
        lines.append(
            f"FAILED {run.experiment}/{run.run_id} ({run.setting} seed={run.seed}): "
            f"{outcome.error}{where}"
        )
    if result.failed:
        lines.append("fix the cause and rerun the same command: finished runs are skipped")
    return "\n".join(lines)
