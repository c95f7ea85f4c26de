"""What a sweep returns: each run's :class:`RunOutcome`, by setting, in a :class:`SweepResult`.

Its own module so that the sweep (:mod:`.sweep`), its progress display (:mod:`.progress`) and
the CLI (:mod:`.command`) share the types without importing one another (and without torch).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, NamedTuple

from d2cbrl.catalog import RunSpec

__all__ = ["RunGroup", "RunOutcome", "Status", "SweepResult"]

Status = Literal["finished", "skipped", "failed"]


@dataclass(frozen=True)
class RunOutcome:
    """What became of one run in a sweep.

    ``status``: ``"finished"`` (trained, or resumed, now), ``"skipped"`` (had finished
    before) or ``"failed"`` (``error`` holds ``"Type: message"``; the traceback is in
    ``run_dir / "error.txt"``). ``copied_from``: the folder of the same run in another
    experiment that this one's files were copied from (not trained here), else None.
    """

    run: RunSpec
    run_dir: Path
    status: Status
    summary: dict[str, Any] | None
    error: str | None = None
    seconds: float = 0.0
    copied_from: Path | None = None


class RunGroup(NamedTuple):
    """The runs of one setting (one label) of one experiment: its seeds."""

    experiment: str
    label: dict[str, Any]
    outcomes: list[RunOutcome]


@dataclass(frozen=True)
class SweepResult:
    """Every run's outcome, in the order the runs were given."""

    out_dir: Path
    outcomes: tuple[RunOutcome, ...]

    def with_status(self, *statuses: Status) -> list[RunOutcome]:
        """The outcomes whose status is one of ``statuses``."""
        return [o for o in self.outcomes if o.status in statuses]

    @property
    def failed(self) -> list[RunOutcome]:
        """The runs that raised (or whose worker died)."""
        return self.with_status("failed")

    @property
    def ok(self) -> bool:
        """True when every run has finished (now or before)."""
        return not self.failed

    def experiment_dirs(self) -> list[Path]:
        """The experiment folders written, in order of first appearance."""
        names = dict.fromkeys(o.run.experiment for o in self.outcomes)
        return [self.out_dir / name for name in names]

    def groups(self) -> list[RunGroup]:
        """Outcomes grouped by (experiment, label), in order of first appearance."""
        groups: dict[tuple[str, str], RunGroup] = {}
        for outcome in self.outcomes:
            run = outcome.run
            key = (run.experiment, repr(sorted(run.label.items())))
            if key not in groups:
                groups[key] = RunGroup(run.experiment, run.label, [])
            groups[key].outcomes.append(outcome)
        return list(groups.values())
