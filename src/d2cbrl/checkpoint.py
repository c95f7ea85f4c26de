"""Checkpoints that load without unpickling arbitrary objects.

A checkpoint is a ``torch.save`` archive of tensors and plain Python values only, read back with
``torch.load(weights_only=True)``; numpy arrays travel as tagged tensors. Written atomically.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
import torch

from d2cbrl.io import atomic_write_bytes

_NUMPY_TAG = "__numpy__"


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
    buffer = io.BytesIO()
    torch.save(_to_tensors(state), buffer)
    atomic_write_bytes(path, buffer.getvalue())


def load_checkpoint(path: Path) -> dict[str, Any]:
    """Load a checkpoint written by :func:`save_checkpoint` — never unpickles arbitrary objects."""
    try:
        state = torch.load(Path(path), map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises several types for corrupt or unsafe files
        # Only torch's first line: the rest advises weights_only=False, which we never do.
        text = str(error).strip()
        reason = text.splitlines()[0].split(". ")[0] if text else type(error).__name__
        raise ValueError(
            f"{path} is not a valid d2cbrl checkpoint (truncated, corrupt, or not written by "
            f"d2cbrl; it is never unpickled): {reason[:200]}"
        ) from None
    if not isinstance(state, dict):
        raise ValueError(f"{path} is not a valid d2cbrl checkpoint: top level is not a dict")
    return _from_tensors(state)
