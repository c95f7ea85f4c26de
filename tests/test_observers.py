"""The observer protocol of a run: which hook is called when, with what, and that watching
changes nothing; the loop of Algorithm 1 written out from its parts is ``train``."""

from __future__ import annotations

from typing import Any

import numpy as np

from d2cbrl.observers import Observer
from d2cbrl.runs import RunFolder
from d2cbrl.training import Run, train
from tiny_configs import tiny


class Log(Observer):
    """Writes down every hook it is called with, and checks what each step shows."""

    def __init__(self) -> None:
        self.events: list[tuple[Any, ...]] = []
        self.returns: dict[tuple[int, int], float] = {}
        self.episode = -1

    def run_started(self, config: Any, start: int) -> None:
        self.events.append(("run", start))

    def episode_started(self, env: Any, episode: int) -> None:
        self.events.append(("start", episode))
        self.episode = episode

    def step_taken(self, env: Any, outcome: Any) -> None:
        self.events.append(("step", outcome.step))
        acted = np.array([c is not None for c in outcome.choices])
        assert not outcome.reward[~acted].any() and not outcome.reached[~acted].any()
        moved = np.flatnonzero((outcome.cells != outcome.next_cells).any(axis=1))
        assert acted[moved].all()  # only an agent that acted can have moved
        for i in np.flatnonzero(acted):
            key = (self.episode, int(i))
            self.returns[key] = self.returns.get(key, 0.0) + float(outcome.reward[i])

    def episode_finished(self, episode: int, rows: Any) -> None:
        self.events.append(("end", episode, [r["agent"] for r in rows]))

    def close(self) -> None:
        self.events.append(("close",))


def test_an_observer_sees_each_hook_in_order_and_changes_nothing() -> None:
    config = tiny(episodes=4)
    log = Log()
    folder = RunFolder(None, config)
    with folder, Run(config, folder, [log]) as run:  # the loop of train, written out
        for e in range(run.start, config.episodes):
            episode = run.episode(e)
            while not episode.done:
                episode.step()
                run.learner.update()
            run.record(episode.finish())
        result = run.finish()
    assert log.events[-1] == ("close",)
    assert result.episodes == train(config).episodes  # watched or not, and as train makes it

    steps = {
        e: max(int(r["length"]) for r in result.episodes if r["episode"] == e)
        for e in range(config.episodes)
    }  # an episode lasts as long as its last agent
    expected: list[tuple[Any, ...]] = [("run", 0)]
    for e in range(config.episodes):
        expected += [("start", e), *[("step", t) for t in range(steps[e])], ("end", e, [0, 1])]
    assert log.events == [*expected, ("close",)]
    assert log.returns == {(r["episode"], r["agent"]): r["return"] for r in result.episodes}


def test_a_failing_run_still_closes_its_observers() -> None:
    config = tiny(episodes=3)
    log = Log()
    folder = RunFolder(None, config)
    try:
        with folder, Run(config, folder, [log]) as run:
            run.episode(0)
            raise KeyboardInterrupt
    except KeyboardInterrupt:
        pass
    assert log.events == [("run", 0), ("start", 0), ("close",)]


def test_train_many_keeps_its_old_name() -> None:
    from d2cbrl import training
    from d2cbrl.lockstep import train_many

    assert training.train_many is train_many  # ``from d2cbrl.training import train_many``
