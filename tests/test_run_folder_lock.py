"""One writer per run folder: the lock of d2cbrl.io, between real processes, and in ``train``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest

import d2cbrl.training as training
from d2cbrl.io import LOCK_FILE, RunFolderInUse, run_folder_lock
from tiny_configs import tiny

HOLD = """
import sys, time
from d2cbrl.io import run_folder_lock
with run_folder_lock(sys.argv[1]):
    print("locked", flush=True)
    time.sleep(float(sys.argv[2]))
"""

# Trains like `train`, but slowly (0.3 s an episode), so that a second writer meets it.
SLOW_TRAIN = """
import json, sys, time
import d2cbrl.training as training
from d2cbrl.config import TrainConfig
real = training.Episode
def slow(*args, **kwargs):
    time.sleep(0.3)
    return real(*args, **kwargs)
training.Episode = slow
training.train(TrainConfig.from_dict(json.loads(sys.argv[1])), out_dir=sys.argv[2])
"""


def _holder(run_dir: Path, seconds: float) -> subprocess.Popen[str]:
    """Another process that holds ``run_dir``'s lock for ``seconds`` (once it says so)."""
    process = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(run_dir), str(seconds)], stdout=subprocess.PIPE, text=True
    )
    assert process.stdout is not None and process.stdout.readline() == "locked\n"
    return process


def test_a_second_process_is_told_the_folder_is_in_use(tmp_path: Path) -> None:
    holder = _holder(tmp_path, 60)
    try:
        messages: list[str] = []
        start = time.monotonic()
        with pytest.raises(RunFolderInUse, match=r"in use by another process \(pid \d+"):
            with run_folder_lock(tmp_path, timeout=0.5, log=messages.append):
                raise AssertionError("two writers held one run folder")
        assert time.monotonic() - start >= 0.5  # it waited first
        assert len(messages) == 1 and f"pid {holder.pid} " in messages[0]
        assert "waiting up to 0.5 s" in messages[0]
    finally:
        holder.kill()
        holder.wait()
    with run_folder_lock(tmp_path, timeout=0):  # a killed holder leaves no stale lock
        pass


def test_a_waiting_writer_goes_on_when_the_holder_is_done(tmp_path: Path) -> None:
    holder = _holder(tmp_path, 1.0)
    try:
        messages: list[str] = []
        start = time.monotonic()
        with run_folder_lock(tmp_path, timeout=30, log=messages.append):
            assert time.monotonic() - start > 0.5  # only once the holder's second was over
            assert (tmp_path / LOCK_FILE).read_text().startswith(f"pid {os.getpid()} ")
        assert messages and "waiting" in messages[0]
    finally:
        holder.kill()
        holder.wait()
    assert not (tmp_path / LOCK_FILE).exists()  # released: not left among the run's files


def test_the_lock_is_reentrant_in_a_thread_and_exclusive_between_threads(
    tmp_path: Path,
) -> None:
    outcome: list[str] = []

    def other_thread() -> None:
        try:
            with run_folder_lock(tmp_path, timeout=0, log=lambda _: None):
                outcome.append("locked")
        except RunFolderInUse:
            outcome.append("in use")

    with run_folder_lock(tmp_path), run_folder_lock(tmp_path):  # a sweep worker, then train
        thread = threading.Thread(target=other_thread)
        thread.start()
        thread.join()
        assert (tmp_path / LOCK_FILE).exists()
    assert outcome == ["in use"]
    with run_folder_lock(tmp_path, timeout=0):
        pass


def test_train_waits_for_another_writer_of_its_run_folder_and_does_not_redo_the_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    config = tiny("d2cbrl", episodes=4, **{"env.shift_every": 2})
    reference = training.train(config, out_dir=tmp_path / "reference").run_dir
    assert reference is not None
    out = tmp_path / "shared"
    first = subprocess.Popen(
        [sys.executable, "-c", SLOW_TRAIN, json.dumps(config.to_dict()), str(out)],
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        episodes = out / config.run_id() / "episodes.csv"
        deadline = time.monotonic() + 60
        while not (episodes.exists() and len(episodes.read_text().splitlines()) > 1):
            assert first.poll() is None, first.stderr.read() if first.stderr else ""
            assert time.monotonic() < deadline, "the first writer wrote no row"
            time.sleep(0.02)

        def must_not_train(*args: Any, **kwargs: Any) -> Any:
            raise AssertionError("a second writer trained in a run folder being written")

        monkeypatch.setattr(training, "Episode", must_not_train)
        result = training.train(config, out_dir=out)  # waits, then finds the finished run
        first.wait(timeout=60)
    finally:
        first.kill()
        first.wait()
    assert f"in use by another process (pid {first.pid} " in capsys.readouterr().err
    assert first.returncode == 0
    assert result.summary == json.loads((reference / "summary.json").read_text())
    for name in ("episodes.csv", "summary.json"):
        assert (out / config.run_id() / name).read_bytes() == (reference / name).read_bytes()
    assert not (out / config.run_id() / LOCK_FILE).exists()
