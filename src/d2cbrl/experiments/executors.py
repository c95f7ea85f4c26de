"""Where the runs of a sweep execute: in this process, in local worker processes, or on Ray.

An :class:`Executor` has one method, ``map_unordered(fn, items)``, which calls ``fn`` on every
item and yields a :class:`Done` per item as soon as it completes. An exception raised by
``fn`` — or the death of the worker that ran it — comes back in ``Done.error`` instead of
stopping the other items; only an interrupt of the caller (Ctrl-C) or the caller leaving the
iteration early stops everything (the workers are then terminated).

- :class:`SerialExecutor`: one item after the other in this process (tests, debugging, pdb).
- :class:`LocalExecutor`: a pool of ``spawn``-ed worker processes, one torch thread each
  (on these CPUs two 1-thread processes beat one 2-thread process; PERFORMANCE.md).
- :class:`RayExecutor`: a Ray cluster (``pip install 'd2cbrl[ray]'``). Ray is imported only
  here, when such an executor is made.

``fn`` and the items must be picklable for the last two (a module-level function).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from typing import Any, Generic, NamedTuple, Protocol, TypeVar

from d2cbrl import kernels

__all__ = ["Done", "Executor", "LocalExecutor", "RayExecutor", "SerialExecutor"]

T = TypeVar("T")
R = TypeVar("R")

RAY_INSTALL_HINT = "pip install 'd2cbrl[ray]'  (or: pip install 'ray>=2.30')"


class Done(NamedTuple, Generic[T, R]):
    """One completed item: its ``result``, or the ``error`` that ended it (then result None)."""

    item: T
    result: R | None
    error: BaseException | None


class Executor(Protocol):
    """Anything that maps a function over items and yields each :class:`Done` as it comes."""

    def map_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[Done[T, R]]:
        """Call ``fn(item)`` for every item; yield the results in completion order."""
        ...


class SerialExecutor:
    """Runs every item in this process, in order (deterministic; for tests and debugging)."""

    def map_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[Done[T, R]]:
        """Call ``fn`` on each item in turn; an ``Exception`` becomes ``Done.error``."""
        for item in items:
            try:
                result = fn(item)
            except Exception as error:  # KeyboardInterrupt and SystemExit still stop the sweep
                yield Done(item, None, error)
            else:
                yield Done(item, result, None)

    def __repr__(self) -> str:
        return "SerialExecutor()"


def _check_positive(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return value


def _init_worker(environ: dict[str, str]) -> None:
    """Set up a worker process: ``environ`` (the pinned CPU kernels, :mod:`d2cbrl.kernels`)
    set before torch loads, one torch thread, no SIGINT, exit with the parent.

    The parent handles Ctrl-C and terminates its workers; a worker whose parent was killed
    (SIGKILL) exits on its own instead of finishing its run in the background, so that the
    rerun of the sweep is the only process writing to the run folders.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ.update(environ)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    parent = multiprocessing.parent_process()
    if parent is not None:

        def exit_with_parent() -> None:
            parent.join()  # returns when the parent's sentinel closes, i.e. the parent died
            os._exit(1)

        threading.Thread(target=exit_with_parent, name="d2cbrl-parent-watch", daemon=True).start()


def _terminate_workers(pool: ProcessPoolExecutor) -> None:
    """Stop the pool now, killing runs in progress (their checkpoints stay valid)."""
    terminate = getattr(pool, "terminate_workers", None)  # Python ≥ 3.14
    if terminate is not None:
        terminate()
        return
    # Older Pythons have no public way to stop a busy pool: terminate its processes directly.
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.terminate()
    pool.shutdown(wait=True, cancel_futures=True)


class LocalExecutor:
    """A pool of ``workers`` spawned processes on this machine (default: one per CPU).

    ``environ``: variables each worker sets before it imports torch (default: the pinned CPU
    kernels of :func:`d2cbrl.kernels.environment`; ``{}`` leaves the inherited environment).
    """

    def __init__(self, workers: int | None = None, environ: dict[str, str] | None = None) -> None:
        if workers is None:
            workers = os.cpu_count() or 1
        self.workers = _check_positive("workers", workers)
        self.environ = kernels.environment() if environ is None else dict(environ)

    def map_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[Done[T, R]]:
        """Run the items on ``min(workers, len(items))`` fresh processes; none without items."""
        items = list(items)
        if not items:
            return
        pool = ProcessPoolExecutor(
            max_workers=min(self.workers, len(items)),
            mp_context=multiprocessing.get_context("spawn"),  # no fork of a torch-threaded parent
            initializer=_init_worker,
            initargs=(self.environ,),
        )
        try:
            futures: dict[Future[R], T] = {pool.submit(fn, item): item for item in items}
            for future in as_completed(futures):
                item = futures[future]
                try:
                    result = future.result()
                except Exception as error:  # fn raised, or the worker died (BrokenProcessPool)
                    yield Done(item, None, error)
                else:
                    yield Done(item, result, None)
        except BaseException:  # Ctrl-C, or the consumer stopped iterating (GeneratorExit)
            _terminate_workers(pool)
            raise
        pool.shutdown(wait=True)

    def __repr__(self) -> str:
        return f"LocalExecutor(workers={self.workers})"


class RayExecutor:
    """Runs each item as a Ray task on a cluster (``address``), or on a Ray started for it.

    ``address``: None starts a Ray instance on this machine for this executor's lifetime (as
    ``ray.init(address="local")``); ``"auto"`` is the cluster that ``ray start`` started on
    this machine; ``"HOST:PORT"`` is a head node's GCS address (``ray start --head`` prints
    it). :meth:`connect` gives up after ``timeout`` seconds with a ConnectionError naming the
    address (Ray itself retries an unreachable address for ever).

    Needs the optional extra ``pip install 'd2cbrl[ray]'``; every node needs d2cbrl
    installed, and the sweep's output folder must be a shared filesystem path that every node
    sees at the same place (runs write their folders themselves). When the iteration stops
    early (Ctrl-C, SIGTERM, the caller leaving), every task not finished is cancelled with
    ``ray.cancel(force=True)``, which kills its worker.
    """

    def __init__(
        self,
        address: str | None = None,
        num_cpus_per_run: float = 1,
        timeout: float = 30.0,
        environ: dict[str, str] | None = None,
    ) -> None:
        if isinstance(num_cpus_per_run, bool) or not (
            isinstance(num_cpus_per_run, int | float) and num_cpus_per_run > 0
        ):
            raise ValueError(f"num_cpus_per_run must be > 0, got {num_cpus_per_run!r}")
        if address is not None and not isinstance(address, str):
            raise ValueError(f"address must be a string or None, got {address!r}")
        if address is not None and address not in ("auto", "local"):
            _host_port(address)  # a ValueError now, not at connect time
        if isinstance(timeout, bool) or not (isinstance(timeout, int | float) and timeout > 0):
            raise ValueError(f"timeout must be a positive number of seconds, got {timeout!r}")
        try:
            import ray
        except ImportError:
            raise ImportError(
                f"RayExecutor needs Ray, an optional extra of d2cbrl: {RAY_INSTALL_HINT}"
            ) from None
        self._ray = ray
        self.address = address
        self.num_cpus_per_run = num_cpus_per_run
        self.timeout = float(timeout)
        # Set in every task's worker before it imports torch (its runtime_env): the pinned
        # CPU kernels by default (d2cbrl.kernels), whatever the nodes' own environment holds.
        self.environ = kernels.environment() if environ is None else dict(environ)
        self.cancelled = 0  # tasks cancelled when the last iteration stopped early

    @property
    def connected(self) -> bool:
        """Whether this process is connected to Ray (:meth:`connect` succeeded)."""
        return bool(self._ray.is_initialized())

    def describe(self) -> str:
        """Where the tasks run, in words."""
        return "a local Ray" if self.address is None else f"the Ray cluster at {self.address}"

    def connect(self) -> None:
        """Connect to the cluster (or start the local Ray); idempotent.

        A cluster address is checked first, within ``timeout`` seconds: a TCP connect to a
        ``HOST:PORT``, then ``ray.init`` in a child process that is killed at the deadline
        (``ray.init`` retries an unreachable cluster for ever, deaf to signals, and must run
        in the main thread). ConnectionError naming the address when either fails. The
        caller's SIGTERM handler survives ``ray.init`` (which installs its own).
        """
        ray = self._ray
        if self.connected:
            return
        if self.address is not None:
            deadline = time.monotonic() + self.timeout
            if self.address != "auto":
                _probe(self.address, self.timeout)  # refused / unroutable: say so at once
            _check_cluster(self.address, max(deadline - time.monotonic(), 1.0), self.timeout)
        kwargs: dict[str, Any] = {"address": self.address or "local"}
        if self.address is None:
            kwargs["include_dashboard"] = False  # a throwaway Ray needs no dashboard
        on_sigterm = signal.getsignal(signal.SIGTERM)
        try:
            ray.init(**kwargs)
        except Exception as error:
            raise ConnectionError(f"could not connect to {self.describe()}: {error}") from error
        finally:
            if threading.current_thread() is threading.main_thread() and on_sigterm is not None:
                signal.signal(signal.SIGTERM, on_sigterm)

    def map_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[Done[T, R]]:
        """Submit one task per item (``num_cpus_per_run`` CPUs each); yield them as they end."""
        items = list(items)
        self.cancelled = 0
        if not items:
            return
        self.connect()
        ray = self._ray
        options: dict[str, Any] = {"num_cpus": self.num_cpus_per_run}
        # A local Ray started by this process inherits its environment: a runtime_env is needed
        # only where that differs (a cluster, or a caller that did not pin its own process).
        inherited = self.address is None and all(
            os.environ.get(name) == value for name, value in self.environ.items()
        )
        if self.environ and not inherited:
            options["runtime_env"] = {"env_vars": self.environ}
        remote = ray.remote(**options)(fn)
        index = {remote.remote(item): i for i, item in enumerate(items)}
        pending = list(index)
        try:
            while pending:
                # A timeout, so that Ctrl-C and SIGTERM are handled between waits.
                ready, pending = ray.wait(pending, num_returns=1, timeout=1.0)
                for ref in ready:
                    item = items[index[ref]]
                    try:
                        result = ray.get(ref)
                    except Exception as error:  # the task raised, or its worker/node died
                        yield Done(item, None, error)
                    else:
                        yield Done(item, result, None)
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            self.cancelled = len(pending)
            raise

    def __repr__(self) -> str:
        return (
            f"RayExecutor(address={self.address!r}, num_cpus_per_run={self.num_cpus_per_run}, "
            f"timeout={self.timeout:g})"
        )


def _host_port(address: str) -> tuple[str, int]:
    """``[ray://]HOST:PORT`` → (host, port); ValueError naming the address otherwise."""
    rest = address.removeprefix("ray://")
    host, _, port = rest.rpartition(":")
    host = host.strip("[]")  # [IPv6]:port
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(
            f"Ray address {address!r} is not HOST:PORT (e.g. 10.0.0.1:6379), 'auto' or None"
        )
    return host, int(port)


def _probe(address: str, timeout: float) -> None:
    """A TCP connect to the address: ConnectionError naming it when nothing listens there."""
    host, port = _host_port(address)
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as error:
        reason = "timed out" if isinstance(error, TimeoutError) else error.strerror or error
        raise ConnectionError(
            f"cannot reach the Ray cluster at {address}: {reason} (is `ray start --head` "
            "running there, and is this its GCS address?)"
        ) from None


# ray.init in a child process: its last line says how it went.
_CHECK_CLUSTER = """
import logging, sys
import ray
try:
    ray.init(address=sys.argv[1], logging_level=logging.ERROR, log_to_driver=False)
    ray.shutdown()
except Exception as error:
    print(f"{type(error).__name__}: {error}", flush=True)
    sys.exit(1)
"""


def _check_cluster(address: str, seconds: float, timeout: float) -> None:
    """Connect to ``address`` from a child process killed after ``seconds``."""
    try:
        check = subprocess.run(
            [sys.executable, "-c", _CHECK_CLUSTER, address],
            capture_output=True,
            text=True,
            timeout=seconds,
        )
    except subprocess.TimeoutExpired:
        raise ConnectionError(
            f"could not connect to the Ray cluster at {address} within {timeout:g} s "
            "(--ray-timeout): is it up (`ray status` on its head node), and is this its "
            "GCS address?"
        ) from None
    if check.returncode != 0:
        lines = (check.stdout or check.stderr).strip().splitlines() or ["no output"]
        raise ConnectionError(f"could not connect to the Ray cluster at {address}: {lines[-1]}")
