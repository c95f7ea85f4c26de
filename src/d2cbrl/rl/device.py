"""The torch device a run trains on: the config's ``device``, checked where a run begins.

The config tree holds a concrete device (``"cpu"`` or ``"cuda"``) because the device is part of
a run's identity (float results differ across devices). ``"auto"`` is a request, not an
identity: :func:`resolve_device` turns it into one, and the CLI calls it before it builds the
config. The config itself cannot ask torch (it is read by layers that never import torch).
"""

from __future__ import annotations

import torch

DEVICES = ("auto", "cpu", "cuda")


def resolve_device(name: str) -> torch.device:
    """``"auto"`` → cuda where torch sees a GPU, else cpu; ``"cpu"`` / ``"cuda"`` as named.

    ValueError naming ``device`` for an unknown name, or for cuda on a machine without one.
    """
    if name not in DEVICES:
        raise ValueError(f"device must be one of {', '.join(DEVICES)}, got {name!r}")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        built = "without CUDA" if torch.version.cuda is None else f"with CUDA {torch.version.cuda}"
        raise ValueError(
            f"device is 'cuda', but torch sees no GPU (torch {torch.__version__}, built {built}); "
            "use --device cpu or --device auto"
        )
    return torch.device(name)
