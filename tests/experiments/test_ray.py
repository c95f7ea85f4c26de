"""The Ray executor for real: a local Ray started by the command, an unreachable cluster, SIGTERM.

Marked ``ray`` (``pytest -m ray`` runs only these). The ``test`` extra installs Ray, so they
always run with the rest of the suite (CI included); a missing Ray is an error, not a skip.
"""

from __future__ import annotations

import shlex
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from experiments.helpers import assert_same_results

pytestmark = pytest.mark.ray

import ray  # noqa: F401, E402  # the test extra installs it; imported here so a missing Ray fails

SWEEP = [sys.executable, "-m", "d2cbrl.cli", "sweep"]


def _sweep(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SWEEP, *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def silent_port() -> Iterator[int]:
    """A port that accepts TCP connections and never answers (not a Ray GCS)."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(16)
    try:
        yield server.getsockname()[1]
    finally:
        server.close()


@pytest.mark.parametrize("where", ["refused", "silent"])
def test_an_unreachable_cluster_fails_in_bounded_time_before_any_write(
    tmp_path: Path, where: str, request: pytest.FixtureRequest
) -> None:
    address = (
        "127.0.0.1:1"
        if where == "refused"
        else f"127.0.0.1:{request.getfixturevalue('silent_port')}"
    )
    out = tmp_path / "out"
    start = time.monotonic()
    done = _sweep(
        *("exp1-coords", "--profile", "smoke", "--executor", "ray", "--address", address),
        *("--ray-timeout", "4", "--out", str(out)),
        timeout=60,
    )
    seconds = time.monotonic() - start
    assert done.returncode == 2
    assert "d2cbrl sweep: error: --executor ray: " in done.stderr and address in done.stderr
    if where == "refused":
        assert "Connection refused" in done.stderr
    elif "within 4 s (--ray-timeout)" in done.stderr:
        assert seconds >= 4  # killed at the deadline
    else:
        # Some Ray releases give up on a silent port by themselves, before the deadline, with
        # an error of their own (Ray 2.61 on this project's CI machines: "AuthenticationError:
        # Token authentication is enabled on this client…"): reported as it is, also in time.
        assert f"could not connect to the Ray cluster at {address}: " in done.stderr
    assert seconds < 4 + 20  # the timeout, plus starting Python and importing torch
    assert not out.exists()  # no sweep.json, no run folder


def test_a_ray_sweep_stopped_by_sigterm_then_rerun_gives_the_serial_results(
    tmp_path: Path, reference: Callable[[str], Path]
) -> None:
    """A smoke sweep on a local Ray that the command starts, SIGTERM half-way, then the
    printed rerun at once: byte-identical to the serial sweep (and so to the local executor's,
    test_executors), with runs resumed, and run from the start, on Ray."""
    out = tmp_path / "results"
    folder = out / "exp1-nocoords"
    command = [
        *SWEEP,
        *("exp1-nocoords", "--profile", "smoke", "--executor", "ray"),
        *("--checkpoint-every", "1", "--out", str(out), "--no-progress"),
    ]
    for attempt in range(3):
        sweep = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 180  # Ray's start on a busy 2-core machine: > 90 s seen
            while not list(folder.glob("*/checkpoint.pt")):  # a run is half-way
                assert sweep.poll() is None, sweep.communicate()
                assert time.monotonic() < deadline, "no checkpoint appeared"
                time.sleep(0.02)
            sweep.send_signal(signal.SIGTERM)
            stdout, stderr = sweep.communicate(timeout=60)
        finally:
            sweep.kill()
        # Two races make the scenario run again (any other outcome is judged below):
        # Ray 2.x can abort its own driver when a force-cancelled task completes at the same
        # moment ("Check failed: … Tried to complete task that was not pending", which Ray
        # itself calls a bug in Ray); and the half-way run can finish between its checkpoint
        # appearing and the SIGTERM arriving (smoke runs are short), leaving nothing to resume.
        ray_bug = sweep.returncode != 143 and "discovered a bug in Ray" in stderr
        finished_first = sweep.returncode == 143 and "will resume from" not in stdout
        if not (ray_bug or finished_first) or attempt == 2:
            break
        shutil.rmtree(out)
    assert sweep.returncode == 143, stderr
    assert "interrupted (SIGTERM)" in stdout
    assert "Cancelled" in stdout and "Ray tasks" in stdout
    assert "will resume from their last checkpoint" in stdout
    rerun = stdout.split("To continue: ", 1)[1].splitlines()[0]
    assert shlex.split(rerun)[:2] == ["d2cbrl", "sweep"]
    assert shlex.split(rerun)[2:] == [
        *("exp1-nocoords", "--profile", "smoke", "--out", str(out), "--executor", "ray"),
        *("--checkpoint-every", "1", "--no-progress"),
    ]

    done = _sweep(*shlex.split(rerun)[2:])  # at once: no cancelled worker may still write
    assert done.returncode == 0, done.stderr
    assert "3 runs in" in done.stdout
    assert_same_results(out, reference("exp1-nocoords"), "exp1-nocoords")
    assert not list(folder.glob("*/checkpoint.pt")) and not list(out.rglob(".lock"))
