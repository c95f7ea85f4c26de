"""Atomic file writes and checkpoints that load without unpickling arbitrary objects.

A crash or a SIGKILL at any moment leaves either the old file or the new one, never a torn
one: every write goes to a temporary file in the same folder, is fsync'ed, then
``os.replace``d into place. Checkpoints are ``torch.save`` archives of tensors and Python
primitives only, read back with ``torch.load(weights_only=True)``; numpy arrays travel as
tagged tensors.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

_NUMPY_TAG = "__numpy__"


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


def _to_tensors(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return {_NUMPY_TAG: torch.from_numpy(np.ascontiguousarray(obj).copy())}
    if isinstance(obj, dict):
        return {key: _to_tensors(value) for key, value in obj.items()}
    if isinstance(obj, list | tuple):
        return type(obj)(_to_tensors(value) for value in obj)
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _from_tensors(obj: Any) -> Any:
    if isinstance(obj, dict):
        if set(obj) == {_NUMPY_TAG}:
            return obj[_NUMPY_TAG].numpy()
        return {key: _from_tensors(value) for key, value in obj.items()}
    if isinstance(obj, list | tuple):
        return type(obj)(_from_tensors(value) for value in obj)
    return obj


def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    """Atomically save a nested dict of tensors, numpy arrays and primitives."""
    import io as _io

    buffer = _io.BytesIO()
    torch.save(_to_tensors(state), buffer)
    atomic_write_bytes(path, buffer.getvalue())


def load_checkpoint(path: Path) -> dict[str, Any]:
    """Load a checkpoint written by :func:`save_checkpoint` — never unpickles arbitrary objects."""
    try:
        state = torch.load(Path(path), map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises several types for corrupt or unsafe files
        raise ValueError(f"{path} is not a valid d2cbrl checkpoint: {error}") from None
    if not isinstance(state, dict):
        raise ValueError(f"{path} is not a valid d2cbrl checkpoint: top level is not a dict")
    return _from_tensors(state)
