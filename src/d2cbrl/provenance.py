"""Which code made a run: the git commit of the running d2cbrl source, and whether (and how)
the tree differed from it. Torch-free, so that the CLI can check the tree before a sweep.

A paper-profile sweep refuses a tree whose tracked sources differ from its commit
(``d2cbrl sweep --allow-dirty`` overrides it); a run made from such a tree records
``<commit>+dirty`` and the SHA-256 of the diff (:func:`source_diff_sha256`) in its
``config.json``.
"""

from __future__ import annotations

import functools
import hashlib
import subprocess
from pathlib import Path

__all__ = ["SOURCE", "source_commit", "source_diff_sha256"]

#: The folder of the running d2cbrl source.
SOURCE = Path(__file__).resolve().parent


def _git(*args: str) -> str:
    done = subprocess.run(
        ["git", *args], cwd=SOURCE, capture_output=True, text=True, timeout=10, check=True
    )
    return done.stdout


@functools.cache
def source_commit() -> str | None:
    """The git commit of the d2cbrl source that is running, with ``+dirty`` if its tracked
    files differ from that commit; None outside a git checkout (e.g. an installed wheel).

    Read once per process, at its first call (a sweep worker's is when it starts its first run,
    right after it imported the code): a commit made in the checkout while a long sweep runs
    is not the code its running processes imported, and must not be recorded as theirs."""
    try:
        commit = _git("rev-parse", "HEAD").strip()
        dirty = _git("status", "--porcelain", "--untracked-files=no", "--", str(SOURCE)).strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{commit}+dirty" if dirty else commit


@functools.cache
def source_diff_sha256() -> str | None:
    """SHA-256 of ``git diff HEAD`` over the running source when it differs from its commit
    (what a ``+dirty`` run ran, beyond the commit); None for a clean or non-git source. Read
    once per process, like :func:`source_commit`."""
    commit = source_commit()
    if commit is None or not commit.endswith("+dirty"):
        return None
    try:
        diff = _git("diff", "HEAD", "--", str(SOURCE))
    except (OSError, subprocess.SubprocessError):
        return None
    return hashlib.sha256(diff.encode()).hexdigest()
