"""Observers of a run of Algorithm 1: what watches training without taking part in it.

The loop of :mod:`d2cbrl.training` calls every :class:`Observer` of a run at fixed points —
the run's start, each episode's start (after line 5), each environment step (after line 22
and the learner's lines 24–25) and each episode's end (after lines 29–33) — and
:meth:`Observer.close` when the run ends, fails or is stopped. An observer only reads what it
is shown (and may render the environment, which draws from no random stream), so a run's
files are byte-identical with and without it. The observers d2cbrl has: :class:`ProgressBar`
(here), :class:`~d2cbrl.monitor.TensorBoard` and :class:`~d2cbrl.recording.Recorder` /
:class:`~d2cbrl.recording.Frames`.
"""

from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from d2cbrl.config import TrainConfig
    from d2cbrl.env import EpisodicGridEnv
    from d2cbrl.runs import EpisodeRows
    from d2cbrl.steps import StepOutcome

__all__ = ["Observer", "ProgressBar"]


class Observer:
    """Hooks of a run, each a no-op here; an observer overrides those it needs.

    ``needs_frames``: the run's environment renders ``rgb_array`` frames (``env.render()``)."""

    needs_frames = False

    def run_started(self, config: TrainConfig, start: int) -> None:
        """The run begins training at episode ``start`` (0, or a resumed run's checkpoint)."""

    def episode_started(self, env: EpisodicGridEnv, episode: int) -> None:
        """Episode ``episode`` has been reset (line 5)."""

    def step_taken(self, env: EpisodicGridEnv, outcome: StepOutcome) -> None:
        """The environment made a step (line 22) and the learner took it in (lines 24–25)."""

    def episode_finished(self, episode: int, rows: EpisodeRows) -> None:
        """Episode ``episode`` ended (lines 29–33) with ``rows``, one per agent."""

    def close(self) -> None:
        """The run ended, failed or was stopped."""


class ProgressBar(Observer):
    """A tqdm bar showing episode, recent success rate and case-base size.

    ``position``: the bar's line (several runs of one process each have their own)."""

    def __init__(self, position: int | None = None) -> None:
        self.position = position
        self.bar = None
        self.recent: deque[float] = deque(maxlen=10)

    def run_started(self, config: TrainConfig, start: int) -> None:
        from tqdm import tqdm

        self.bar = tqdm(
            total=config.episodes,
            initial=start,
            desc=f"{config.algo} {config.run_id()}",
            unit="ep",
            dynamic_ncols=True,
            position=self.position,
        )

    def episode_finished(self, episode: int, rows: EpisodeRows) -> None:
        self.recent.append(float(np.mean([r["success"] for r in rows])))
        if self.bar is not None:
            self.bar.set_postfix(
                success=f"{np.mean(self.recent):.2f}",
                cases=int(max(r["case_base_size"] for r in rows)),
                refresh=False,
            )
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
