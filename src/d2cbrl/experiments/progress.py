"""A sweep's progress: the episodes of all its runs, read from the run folders.

Every run appends its rows to ``<run_dir>/episodes.csv`` as it goes (one row per agent and
episode), so the driver counts a run's episodes by counting that file's lines — for every
executor alike (serial, local processes, Ray nodes on a shared filesystem), with no channel
from the workers. Finished runs count fully, running ones as they go, resumed ones from where
their checkpoint left them (a resume rewrites the file from the checkpoint's rows).

On a terminal: a tqdm bar over episodes with an ETA from the measured throughput. Otherwise
(CI logs, ``nohup``, a pipe): a plain line every ``interval`` seconds, no carriage returns.
Either way, one line per finished run with its headline metrics, on stdout.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Collection, Sequence
from pathlib import Path
from typing import IO, Any

from d2cbrl.catalog import RunSpec
from d2cbrl.experiments.outcomes import RunOutcome

__all__ = ["EpisodeCounter", "SweepProgress", "run_line"]

POLL_S = 0.5  # how often the run folders are looked at
PLAIN_INTERVAL_S = 30.0  # seconds between two plain progress lines (not a terminal)


class EpisodeCounter:
    """The number of complete episodes in one (growing) ``episodes.csv``.

    Reads only what was appended since the last look; a rewritten file (a resume, the final
    atomic rewrite) is counted again from its start.
    """

    def __init__(self, path: Path, n_agents: int) -> None:
        self.path = path
        self.n_agents = n_agents
        self._identity: tuple[int, int] | None = None  # (device, inode) of the counted file
        self._offset = 0
        self._lines = 0

    def episodes(self) -> int:
        """Complete episodes in the file now (0 when it does not exist yet)."""
        try:
            with self.path.open("rb") as stream:
                stat = os.fstat(stream.fileno())
                identity = (stat.st_dev, stat.st_ino)
                if identity != self._identity or stat.st_size < self._offset:
                    self._identity, self._offset, self._lines = identity, 0, 0
                if stat.st_size > self._offset:
                    stream.seek(self._offset)
                    data = stream.read(stat.st_size - self._offset)
                    complete = data.rfind(b"\n") + 1  # a half-written last line waits
                    self._lines += data.count(b"\n", 0, complete)
                    self._offset += complete
        except FileNotFoundError:
            return 0
        return max(self._lines - 1, 0) // self.n_agents  # minus the header


def _duration(seconds: float) -> str:
    seconds = round(seconds)
    if seconds < 60:
        return f"{seconds} s"
    minutes, seconds = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes} min {seconds:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


def _metric(summary: dict[str, Any], key: str) -> str:
    value = summary.get(key)
    return "n/a" if value is None else f"{value:.2f}" if isinstance(value, float) else str(value)


def run_line(outcome: RunOutcome) -> str:
    """One finished (or failed) run: where, which setting, its headline metrics, its time."""
    run = outcome.run
    where = f"{run.experiment}/{run.run_id}  {run.setting} seed={run.seed}"
    if outcome.summary is None:
        return f"failed    {where}  {outcome.error}"
    summary = outcome.summary
    if outcome.copied_from is not None:
        return f"copied    {where}  from {outcome.copied_from} (the same run)"
    return (
        f"finished  {where}  success {_metric(summary, 'success_rate')}  "
        f"reward {_metric(summary, 'average_reward')}  "
        f"stored cases {_metric(summary, 'stored_cases')}  ({_duration(outcome.seconds)})"
    )


class SweepProgress:
    """The progress of one sweep, shown while it runs (or nothing, when disabled).

    ``finished`` holds the positions of the runs that had finished before (they count fully);
    ``copies`` those that will be copied from the same run of another experiment, not trained
    (they count as runs, not as episodes, so that the rate and ETA are those of training);
    :meth:`done` reports each run that ends now. A thread polls the run folders meanwhile.
    """

    def __init__(
        self,
        runs: Sequence[RunSpec],
        run_dirs: Sequence[Path],
        finished: set[int],
        *,
        copies: Collection[int] = (),
        label: str,
        enabled: bool = True,
        interval: float = PLAIN_INTERVAL_S,
        poll: float = POLL_S,
        stream: IO[str] | None = None,
    ) -> None:
        self.enabled = enabled
        self.label = label
        self.interval = interval
        self.poll = poll
        self.stream = stream if stream is not None else sys.stderr
        self.n_runs = len(runs)
        self._copies = set(copies) - finished
        self._episodes = [
            0 if i in self._copies else run.config.episodes for i, run in enumerate(runs)
        ]
        self.total = sum(self._episodes)
        self._counters = {
            i: EpisodeCounter(run_dirs[i] / "episodes.csv", runs[i].config.env.n_agents)
            for i in range(len(runs))
            if i not in finished and i not in self._copies
        }
        self._finished_episodes = sum(self._episodes[i] for i in finished)
        self._counts = {"finished": len(finished), "failed": 0}
        self._guard = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._bar: Any = None
        self._start_time = time.monotonic()
        self._start_done = self._done()
        self._last_plain = self._start_time

    # -- counting --------------------------------------------------------------------------

    def _done(self) -> int:
        running = sum(
            min(counter.episodes(), self._episodes[i]) for i, counter in self._counters.items()
        )
        return self._finished_episodes + running

    def _rate_and_eta(self, done: int) -> tuple[float | None, float | None]:
        elapsed = time.monotonic() - self._start_time
        gained = done - self._start_done
        if gained <= 0 or elapsed <= 0:
            return None, None
        rate = gained / elapsed
        return rate, (self.total - done) / rate

    def status(self, final: bool = False) -> str:
        """One plain line: episodes done of all, runs done, throughput and ETA (or time)."""
        with self._guard:
            done = self._done()
            counts = dict(self._counts)
        rate, eta = self._rate_and_eta(done)
        percent = 100 * done / self.total if self.total else 100.0
        line = (
            f"{self.label}: {done}/{self.total} episodes ({percent:.0f} %), "
            f"{counts['finished']}/{self.n_runs} runs finished"
        )
        if counts["failed"]:
            line += f", {counts['failed']} failed"
        if final:
            line += f" in {_duration(time.monotonic() - self._start_time)}"
            if rate is not None:
                line += f" ({rate * 60:.1f} episodes/min)"
        elif rate is not None and eta is not None:
            line += f"; {rate * 60:.1f} episodes/min, ETA {_duration(eta)}"
        return line

    # -- showing ---------------------------------------------------------------------------

    def start(self) -> None:
        """Show the starting point and begin polling the run folders."""
        if not self.enabled:
            return
        skipped = self._counts["finished"]
        if skipped:
            self._write(f"{skipped} of {self.n_runs} runs had finished before: skipped")
        if self.stream.isatty():
            from tqdm import tqdm

            self._bar = tqdm(
                total=self.total,
                initial=self._start_done,
                desc=self.label,
                unit="ep",
                dynamic_ncols=True,
                file=self.stream,
            )
            self._bar.set_postfix(self._counts)
        else:
            print(self.status(), file=self.stream, flush=True)
        self._thread = threading.Thread(target=self._watch, name="d2cbrl-progress", daemon=True)
        self._thread.start()

    def _watch(self) -> None:
        while not self._stop.wait(self.poll):
            self._refresh()

    def _refresh(self) -> None:
        if self._bar is not None:
            with self._guard:
                self._bar.n = self._done()
                self._bar.set_postfix(self._counts, refresh=False)
                self._bar.refresh()
        elif time.monotonic() - self._last_plain >= self.interval:
            self._last_plain = time.monotonic()
            print(self.status(), file=self.stream, flush=True)

    def _write(self, line: str) -> None:
        if self._bar is not None:
            self._bar.write(line, file=sys.stdout)
        else:
            print(line, flush=True)

    def done(self, position: int, outcome: RunOutcome) -> None:
        """Run ``position`` ended: count it, and print its line."""
        with self._guard:
            counter = self._counters.pop(position, None)
            if outcome.status == "failed":
                self._counts["failed"] += 1
                reached = min(counter.episodes(), self._episodes[position]) if counter else 0
                self._finished_episodes += reached
                self.total -= self._episodes[position] - reached  # it will not get further
                if self._bar is not None:
                    self._bar.total = self.total
            else:
                self._counts["finished"] += 1
                self._finished_episodes += self._episodes[position]
            if self.enabled:
                self._write(run_line(outcome))
        if self.enabled:
            self._refresh()

    def close(self) -> None:
        """Stop polling; leave the final state on screen (or in the log)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if not self.enabled:
            return
        if self._bar is not None:
            with self._guard:
                self._bar.n = self._done()
                self._bar.set_postfix(self._counts, refresh=False)
                self._bar.close()
        else:
            print(self.status(final=True), file=self.stream, flush=True)
