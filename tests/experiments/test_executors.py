"""Executors: serial, local processes (determinism, errors, SIGKILL), Ray's missing extra."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from d2cbrl.catalog import experiment_runs
from d2cbrl.experiments.executors import LocalExecutor, RayExecutor, SerialExecutor
from d2cbrl.experiments.sweep import run_sweep
from experiments.helpers import assert_same_results


def test_serial_executor_runs_in_order_and_returns_errors() -> None:
    done = list(SerialExecutor().map_unordered(int, ["1", "x", "3"]))
    assert [(d.item, d.result) for d in done] == [("1", 1), ("x", None), ("3", 3)]
    assert isinstance(done[1].error, ValueError) and done[0].error is None


def test_serial_executor_lets_an_interrupt_through() -> None:
    def interrupted(item: int) -> int:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        list(SerialExecutor().map_unordered(interrupted, [1]))


def test_local_workers_have_one_thread_ignore_sigint_and_report_errors() -> None:
    # Module-level callables only (the workers are spawned): builtins suit a probe.
    probes = [
        "__import__('torch').get_num_threads()",
        "__import__('signal').getsignal(2) == __import__('signal').SIG_IGN",
        "1/0",
    ]
    done = {d.item: d for d in LocalExecutor(2).map_unordered(eval, probes)}
    assert done[probes[0]].result == 1
    assert done[probes[1]].result is True
    assert isinstance(done[probes[2]].error, ZeroDivisionError)


def test_a_worker_that_dies_comes_back_as_an_error() -> None:
    done = list(LocalExecutor(1).map_unordered(os._exit, [3]))
    assert len(done) == 1 and done[0].result is None
    assert "terminated abruptly" in str(done[0].error)


def test_local_executor_without_items_starts_no_process() -> None:
    assert list(LocalExecutor(2).map_unordered(os._exit, [])) == []


@pytest.mark.parametrize("workers", [0, -1, 1.5, True])
def test_bad_worker_counts_are_value_errors(workers: object) -> None:
    with pytest.raises(ValueError, match="workers"):
        LocalExecutor(workers)  # type: ignore[arg-type]


def test_default_workers_is_the_cpu_count() -> None:
    assert LocalExecutor().workers == (os.cpu_count() or 1)


def test_local_processes_give_the_serial_results(tmp_path: Path, reference: Callable) -> None:
    runs = experiment_runs("exp1-coords", "smoke")[:2]
    result = run_sweep(runs, tmp_path, executor=LocalExecutor(2), progress=False)
    assert result.ok and {o.status for o in result.outcomes} == {"finished"}
    ref = reference("exp1-coords")
    for run in runs:
        for name in ("episodes.csv", "summary.json"):
            ours = tmp_path / "exp1-coords" / run.run_id / name
            assert ours.read_bytes() == (ref / "exp1-coords" / run.run_id / name).read_bytes()


def test_ray_executor_without_ray_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    with pytest.raises(ImportError, match=r"pip install 'd2cbrl\[ray\]'"):
        RayExecutor()


def test_ray_executor_checks_its_arguments_first() -> None:
    with pytest.raises(ValueError, match="num_cpus_per_run"):
        RayExecutor(num_cpus_per_run=0)


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid`` (Linux /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def _kill(pids: list[int]) -> None:
    """SIGKILL those of ``pids`` that are still our multiprocessing workers."""
    for pid in pids:
        try:
            if b"multiprocessing" in Path(f"/proc/{pid}/cmdline").read_bytes():
                os.kill(pid, signal.SIGKILL)
        except OSError:
            pass


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_a_busy_worker_exits_when_its_parent_is_killed() -> None:
    busy = "print('busy', flush=True) or __import__('time').sleep(120)"
    script = (
        "from d2cbrl.experiments.executors import LocalExecutor\n"
        f"list(LocalExecutor(1).map_unordered(eval, [{busy!r}]))\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert parent.stdout is not None and parent.stdout.readline() == "busy\n"
    workers = _children(parent.pid)
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    try:
        deadline = time.monotonic() + 10  # long before the worker's 120 s task would end
        while any(_alive(pid) for pid in workers):
            assert time.monotonic() < deadline, "a busy worker outlived its killed parent"
            time.sleep(0.05)
    finally:
        _kill(workers)  # leave no orphan behind when the test fails


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_sigkill_mid_sweep_then_rerun_continues_to_the_same_results(
    tmp_path: Path, reference: Callable
) -> None:
    out = tmp_path / "results"
    command = [
        *(sys.executable, "-m", "d2cbrl.cli", "sweep", "exp1-nocoords", "--profile", "smoke"),
        *("--workers", "2", "--checkpoint-every", "1", "--out", str(out), "--no-progress"),
    ]
    folder = out / "exp1-nocoords"
    sweep = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while not list(folder.glob("*/checkpoint.pt")):  # a run is half-way
        assert sweep.poll() is None, sweep.stderr.read() if sweep.stderr else ""
        assert time.monotonic() < deadline, "no checkpoint appeared"
        time.sleep(0.005)
    workers = _children(sweep.pid)
    sweep.send_signal(signal.SIGKILL)
    sweep.wait()
    assert workers, "the sweep ran no worker process"
    assert any(
        (d / "checkpoint.pt").exists() and not (d / "summary.json").exists()
        for d in folder.iterdir()
    ), "killed too late to test a resume"
    try:
        deadline = time.monotonic() + 10
        while any(_alive(pid) for pid in workers):  # orphaned workers exit on their own
            assert time.monotonic() < deadline, "workers outlived their killed parent"
            time.sleep(0.05)
    finally:
        _kill(workers)

    rerun = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    assert "3 runs in" in rerun.stdout
    assert_same_results(out, reference("exp1-nocoords"), "exp1-nocoords")
    assert not list(folder.glob("*/checkpoint.pt"))
