"""How long training took: ``<out>/<experiment>/timings.csv``, one row per run trained by a sweep.

A run folder holds only what the run computed (``config.json``, ``summary.json``,
``episodes.csv`` are byte-identical on every machine), so the time a run took is kept beside
the run folders, in its experiment folder: the sweep appends a row when a run finishes (one
run per process, the default; ``--runs-per-process K > 1`` shares a process's time among K
runs and records none). A run resumed from a checkpoint is timed from the resume:
``first_episode`` says where the timed part began, so ``episodes − first_episode`` episodes
of it were timed (the episodes before it ran in an earlier, interrupted process whose time
was not recorded).

``wall_s`` is the run's own wall-clock time, ``cpu_s`` the CPU time of the process that
trained it (one torch thread); ``workers`` how many runs the sweep trained at once (empty on
Ray, whose cluster has no fixed number), and ``machine`` the CPU model with its family and
model numbers — the two facts that a time means nothing without. The file is rewritten
atomically with each new row, so a crash loses no row. :func:`read_timings` reads it back
with pandas and names the file and the problem when it is not a timings file.
"""

from __future__ import annotations

import csv
import io
import platform
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from d2cbrl.io import atomic_write_bytes

__all__ = [
    "TIMINGS_FILE",
    "TIMING_COLUMNS",
    "append_timing",
    "empty_timings",
    "machine_name",
    "read_timings",
]

TIMINGS_FILE = "timings.csv"

#: The columns of ``timings.csv``, in file order.
TIMING_COLUMNS = (
    "run_id",
    "algo",
    "seed",
    "first_episode",
    "episodes",
    "wall_s",
    "cpu_s",
    "workers",
    "machine",
    "finished_at",
    "git_commit",
)
_NUMERIC = ("seed", "first_episode", "episodes", "wall_s", "cpu_s")


def machine_name(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU model: the first processor's ``model name`` in ``cpuinfo``, with its ``cpu
    family`` and ``model`` numbers where given (``AMD EPYC (family 23, model 1)``: a virtual
    machine's model name can hide which generation it is, and so why one run took three times
    another's); else ``platform.processor()``."""
    fields: dict[str, str] = {}
    try:
        for line in cpuinfo.read_text(errors="replace").splitlines():
            if not line.strip() and fields:
                break  # the first processor's block ends
            key, _, value = line.partition(":")
            fields.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    name = fields.get("model name")
    if not name:
        return platform.processor() or platform.machine() or "unknown"
    family, model = fields.get("cpu family"), fields.get("model")
    return f"{name} (family {family}, model {model})" if family and model else name


def _check_row(row: Mapping[str, Any]) -> None:
    missing = [c for c in TIMING_COLUMNS if c not in row]
    extra = [c for c in row if c not in TIMING_COLUMNS]
    if missing or extra:
        raise ValueError(
            f"a timing row needs exactly {list(TIMING_COLUMNS)}: missing {missing}, unknown {extra}"
        )


def append_timing(experiment_dir: Path, row: Mapping[str, Any]) -> None:
    """Add ``row`` (every column of :data:`TIMING_COLUMNS`) to ``experiment_dir/timings.csv``.

    The existing file is checked first (ValueError naming it, nothing written, if it is not a
    timings file) and rewritten atomically with the row appended.
    """
    _check_row(row)
    path = Path(experiment_dir) / TIMINGS_FILE
    old = b""
    if path.exists():
        read_timings(path.parent)  # refuses a file that is not ours before touching it
        old = path.read_bytes()
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    if not old:
        writer.writerow(TIMING_COLUMNS)
    writer.writerow(["" if row[c] is None else row[c] for c in TIMING_COLUMNS])
    atomic_write_bytes(path, old + buffer.getvalue().encode("utf-8"))


def empty_timings() -> pd.DataFrame:
    """A timings frame without rows."""
    frame = pd.DataFrame({c: pd.Series(dtype=object) for c in TIMING_COLUMNS})
    return frame.astype({c: float for c in _NUMERIC})


def read_timings(experiment_dir: Path) -> pd.DataFrame:
    """The rows of ``experiment_dir/timings.csv`` (an empty frame with the columns when there is
    no such file). ValueError naming the file when its header or a number is wrong."""
    path = Path(experiment_dir) / TIMINGS_FILE
    if not path.exists():
        return empty_timings()
    try:
        frame = pd.read_csv(path, dtype={"run_id": str, "git_commit": str, "machine": str})
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as error:
        raise ValueError(f"{path} is not a timings file: {error}") from None
    if tuple(frame.columns) != TIMING_COLUMNS:
        raise ValueError(
            f"{path} is not a timings file: columns {list(frame.columns)}, "
            f"expected {list(TIMING_COLUMNS)}"
        )
    for column in _NUMERIC:
        values = pd.to_numeric(frame[column], errors="coerce")
        bad = values.isna() & frame[column].notna()
        if bad.any() or (values < 0).any():
            raise ValueError(f"{path}: column {column} holds a value that is not a number ≥ 0")
        frame[column] = values
    return frame
