"""Live monitoring of training runs in TensorBoard (``--tensorboard DIR``).

:class:`TensorBoardMonitor` writes, after every episode of a run, one scalar per agent and
column of ``episodes.csv`` (``agent{i}/<column>``, :data:`AGENT_COLUMNS`) and a few team
scalars (``team/<name>``, :data:`TEAM_SCALARS`), with the episode as global step, into
``<log_dir>/<run_label>/``. It only reads the episode rows: a run's files are the same with
and without it. :class:`TensorBoard` is the observer (:mod:`d2cbrl.observers`) that gives a
run of training its monitor, in ``<log_dir>/<run_id>/``.

The writer is ``torch.utils.tensorboard.SummaryWriter``, which needs the optional
``tensorboard`` package (``pip install 'd2cbrl[tensorboard]'``); it is imported only when a
monitor is made, so d2cbrl imports without it. :func:`require_tensorboard` checks for it up
front, so that a missing package fails before anything is trained.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

from d2cbrl.episodes import EPISODE_COLUMNS
from d2cbrl.observers import Observer

if TYPE_CHECKING:
    from d2cbrl.config import TrainConfig
    from d2cbrl.runs import EpisodeRows

__all__ = [
    "AGENT_COLUMNS",
    "MISSING_TENSORBOARD",
    "TEAM_SCALARS",
    "TensorBoard",
    "TensorBoardMonitor",
]

MISSING_TENSORBOARD = (
    "--tensorboard needs the tensorboard package: pip install 'd2cbrl[tensorboard]'"
)

#: The columns of ``episodes.csv`` written per agent, as ``agent{i}/<column>``: all but the
#: row's keys and what is the same for every agent of an episode (or fixed by the layout).
AGENT_COLUMNS: tuple[str, ...] = tuple(
    c
    for c in EPISODE_COLUMNS
    if c not in {"episode", "agent", "team_case_base_size", "layout", "shortest_path"}
)


def _mean(column: str) -> Callable[[Sequence[Mapping[str, Any]]], float]:
    return lambda rows: sum(float(r[column]) for r in rows) / len(rows)


def _sum(column: str) -> Callable[[Sequence[Mapping[str, Any]]], float]:
    return lambda rows: sum(float(r[column]) for r in rows)


def _first(column: str) -> Callable[[Sequence[Mapping[str, Any]]], float]:
    return lambda rows: float(rows[0][column])  # the same in every row of the episode


#: ``team/<name>`` → how it is made from the episode's rows (one per agent).
TEAM_SCALARS: dict[str, Callable[[Sequence[Mapping[str, Any]]], float]] = {
    "return": _mean("return"),  # mean over the agents
    "success": _mean("success"),  # the fraction of agents that reached their target
    "length": _mean("length"),
    "collisions": _sum("collisions"),
    "case_collisions": _sum("case_collisions"),
    "case_base_size": _first("team_case_base_size"),  # the cases the whole team holds
    "messages_sent": _sum("messages_sent"),
    "messages_received": _sum("messages_received"),
    "layout": _first("layout"),  # the environment's layout: where the shifts are
}


def require_tensorboard() -> Any:
    """``SummaryWriter``; ImportError naming the extra when tensorboard is not installed."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError as error:
        raise ImportError(MISSING_TENSORBOARD) from error
    return SummaryWriter


class TensorBoardMonitor:
    """The TensorBoard scalars of one run, in ``<log_dir>/<run_label>/``.

    ``start``: the first episode this writer logs (a resumed run's resume episode). Anything
    logged before at that episode or later (by an attempt that died after its last
    checkpoint) is hidden by TensorBoard, so every episode shows once. Use as a context
    manager, or call :meth:`close`.
    """

    def __init__(self, log_dir: Path | str, run_label: str, *, start: int = 0) -> None:
        writer = require_tensorboard()
        self.path = Path(log_dir) / run_label
        self.writer = writer(log_dir=str(self.path), purge_step=start, flush_secs=10)

    def episode(self, episode: int, rows: Sequence[Mapping[str, Any]]) -> None:
        """Write the scalars of ``episode`` from its rows (one per agent, in agent order)."""
        for row in rows:
            agent = int(row["agent"])
            for column in AGENT_COLUMNS:
                if column in row:
                    self.writer.add_scalar(f"agent{agent}/{column}", row[column], episode)
        if rows:
            for name, value in TEAM_SCALARS.items():
                self.writer.add_scalar(f"team/{name}", value(rows), episode)

    def close(self) -> None:
        """Flush and close the event file."""
        self.writer.close()

    def __enter__(self) -> TensorBoardMonitor:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()


class TensorBoard(Observer):
    """A run's :class:`TensorBoardMonitor` in ``<log_dir>/<run_id>/``, from the episode the
    run starts at (a resumed run's checkpoint) until the run ends, fails or is stopped."""

    def __init__(self, log_dir: Path | str) -> None:
        self.log_dir = log_dir
        self.monitor: TensorBoardMonitor | None = None

    def run_started(self, config: TrainConfig, start: int) -> None:
        self.monitor = TensorBoardMonitor(self.log_dir, config.run_id(), start=start)

    def episode_finished(self, episode: int, rows: EpisodeRows) -> None:
        if self.monitor is not None:
            self.monitor.episode(episode, rows)

    def close(self) -> None:
        if self.monitor is not None:
            self.monitor.close()
            self.monitor = None
