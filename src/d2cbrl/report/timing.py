"""How long each experiment took to train: the sum over its runs of ``timings.csv``'s times.

One row per experiment folder with finished runs. Only finished runs count, each once (its last
row, should it have been trained twice); a run resumed from a checkpoint counts the episodes
its row timed (``episodes − first_episode``), so "episodes timed" says how much of the
experiment the times cover. Wall and CPU hours are sums over runs: with W workers the
experiment's wall-clock time is about the wall sum / W.
"""

from __future__ import annotations

from collections.abc import Sequence

from d2cbrl.report.conditions import ExperimentResults
from d2cbrl.report.table import Table
from d2cbrl.timings import TIMINGS_FILE, empty_timings, read_timings

__all__ = ["has_timings", "timing_table"]

_HEADER = (
    "experiment",
    "finished runs",
    "runs timed",
    "episodes timed",
    "wall h (sum over runs)",
    "CPU h (sum over runs)",
    "CPU / wall",
    "workers",
    "machine",
)


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.2f}"


def timing_table(experiments: Sequence[ExperimentResults], name: str = "timings") -> Table:
    """The timing table of ``experiments`` (those with finished runs)."""
    rows: list[tuple[str, ...]] = []
    data: list[tuple[str | int | float, ...]] = []
    notes: list[str] = []
    for e in experiments:
        finished = {run.run_id: run for c in e.conditions for run in c.runs}
        if not finished:
            continue
        try:
            frame = read_timings(e.path)
        except ValueError as error:  # shown, and the experiment counted as untimed
            notes.append(f"`{e.name}`: {error}")
            frame = empty_timings()
        frame = frame[frame["run_id"].isin(list(finished))].drop_duplicates("run_id", keep="last")
        total = sum(run.config.episodes for run in finished.values())
        timed = int((frame["episodes"] - frame["first_episode"]).sum())
        wall, cpu = float(frame["wall_s"].sum()), float(frame["cpu_s"].sum())
        workers = ", ".join(sorted({str(int(w)) for w in frame["workers"].dropna()})) or "—"
        machines = ", ".join(sorted(set(frame["machine"].dropna()))) or "—"
        some = len(frame) > 0
        rows.append(
            (
                f"`{e.name}`",
                str(len(finished)),
                str(len(frame)),
                f"{timed} of {total}",
                _hours(wall) if some else "—",
                _hours(cpu) if some else "—",
                f"{cpu / wall:.2f}" if wall > 0 else "—",
                workers,
                machines,
            )
        )
        data.append((e.name, len(finished), len(frame), timed, total, wall, cpu, workers, machines))
    notes.append(
        "From each experiment folder's `timings.csv` (a row per run a sweep finished, one run "
        "per process). A run resumed from a checkpoint is timed from the resume on, so "
        "'episodes timed' is the part of the finished runs' episodes that the hours cover; runs "
        "finished before timings were recorded have no row. Wall-clock time of an experiment "
        "with W workers ≈ the wall sum / W."
    )
    return Table(
        name=name,
        title="Training time of each experiment",
        header=_HEADER,
        align="lrrrrrrll",
        rows=tuple(rows),
        data_header=(
            "experiment",
            "finished_runs",
            "runs_timed",
            "episodes_timed",
            "episodes_finished",
            "wall_s",
            "cpu_s",
            "workers",
            "machine",
        ),
        data=tuple(data),
        notes=tuple(notes),
    )


def has_timings(experiments: Sequence[ExperimentResults]) -> bool:
    """True when some experiment folder with finished runs holds a ``timings.csv``."""
    return any((e.path / TIMINGS_FILE).exists() for e in experiments if e.conditions)
