"""Atomic file writes, and one writer per run folder.

A crash or a SIGKILL at any moment leaves either the old file or the new one, never a torn
one: every write goes to a temporary file in the same folder, is fsync'ed, then
``os.replace``d into place. :func:`run_folder_lock` makes the process that writes a run folder
the only one: a second writer (a rerun racing orphaned Ray workers, two sweeps on one folder)
waits for it, then gives up with :class:`RunFolderInUse`. (No torch here: the metrics and the
environment layer use this module.)
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

LOCK_FILE = ".lock"
# How long a second writer waits for a run folder by default: longer than orphaned Ray workers
# take to die after their driver (≈ 2 s), shorter than a run.
LOCK_WAIT_S = 60.0
_POLL_S = 0.1


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temp file + fsync + ``os.replace``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_json(path: Path, data: Any) -> None:
    """Pretty, key-sorted, newline-terminated JSON, written atomically."""
    text = json.dumps(data, indent=2, sort_keys=True, ensure_ascii=False) + "\n"
    atomic_write_bytes(path, text.encode())


def read_json(path: Path) -> Any:
    """Read a JSON file, with a clear error naming the file if it is malformed."""
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ValueError(f"{path} does not exist") from None
    except json.JSONDecodeError as error:
        raise ValueError(f"{path} is not valid JSON: {error}") from None


class RunFolderInUse(RuntimeError):
    """Another process holds a run folder's lock (it is writing the run)."""


# The run folders this process holds, per thread: the lock is re-entrant within one thread (a
# sweep's worker holds it around ``train``, which takes it again), while another thread or
# process waits.
_held: dict[tuple[Path, int], int] = {}
_held_guard = threading.Lock()


def _holder(lock_path: Path) -> str:
    try:
        text = lock_path.read_text().strip()
    except OSError:
        text = ""
    return text or "an unknown process"


@contextlib.contextmanager
def run_folder_lock(
    run_dir: Path | str | None,
    *,
    timeout: float | None = None,
    log: Callable[[str], None] | None = None,
) -> Iterator[None]:
    """Hold ``<run_dir>/.lock`` (``fcntl.flock``, exclusive) while the block writes the folder.

    If another process holds it, say so through ``log`` (default: stderr) and wait up to
    ``timeout`` seconds (default :data:`LOCK_WAIT_S`; 0: do not wait), then raise
    :class:`RunFolderInUse`. The OS releases the lock when its holder exits, however it
    exits, so a killed writer never blocks the next one. The file names its holder (pid,
    host) while held and is removed on release, so finished run folders do not keep it.
    Re-entrant within one thread. ``run_dir=None``: no folder, no lock.
    """
    if run_dir is None:
        yield
        return
    run_dir = Path(run_dir)
    key = (run_dir.resolve(), threading.get_ident())
    with _held_guard:
        reentered = key in _held
        if reentered:
            _held[key] += 1
    if reentered:
        try:
            yield
        finally:
            with _held_guard:
                _held[key] -= 1
        return

    lock_path = run_dir / LOCK_FILE
    fd = _acquire(run_dir, lock_path, LOCK_WAIT_S if timeout is None else timeout, log)
    try:
        os.ftruncate(fd, 0)  # a killed holder's file may remain; it names that holder
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()}\n".encode(), 0)
        with _held_guard:
            _held[key] = 1
        try:
            yield
        finally:
            with _held_guard:
                del _held[key]
            lock_path.unlink(missing_ok=True)  # before unlocking: see _acquire
    finally:
        os.close(fd)  # releases the lock


def _acquire(run_dir: Path, lock_path: Path, wait: float, log: Callable[[str], None] | None) -> int:
    """Lock ``lock_path`` and return its descriptor, or raise RunFolderInUse after ``wait`` s.

    A holder removes the file before it unlocks, so a waiter that then gets the lock on the
    removed file checks that the path is still its file and otherwise starts again on the new
    one: two writers can never hold two different files.
    """
    run_dir.mkdir(parents=True, exist_ok=True)
    deadline = time.monotonic() + wait
    said = False
    while True:
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            holder = _holder(lock_path)
            if time.monotonic() >= deadline:
                raise RunFolderInUse(
                    f"run folder {run_dir} in use by another process ({holder}); waited "
                    f"{wait:g} s: rerun once it has finished"
                ) from None
            if not said:
                (log or _print_stderr)(
                    f"run folder {run_dir} in use by another process ({holder}): waiting "
                    f"up to {wait:g} s"
                )
                said = True
            time.sleep(_POLL_S)
            continue
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(lock_path))
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)


def _print_stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)
