"""D²CBRL-DQN: distributed case-based reasoning + DQN for decentralized multi-agent RL.

>>> from d2cbrl import TrainConfig, train
>>> result = train(TrainConfig(algo="d2cbrl", episodes=300, seed=0))   # doctest: +SKIP

``TrainConfig`` and ``train`` are loaded lazily, so ``import d2cbrl.env`` (or ``d2cbrl.cbr``)
never pulls in torch.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"
__all__ = ["EnvConfig", "TrainConfig", "TrainResult", "__version__", "train"]

if TYPE_CHECKING:
    from d2cbrl.config import EnvConfig, TrainConfig
    from d2cbrl.training import TrainResult, train


_LAZY = {
    "TrainConfig": "config",
    "EnvConfig": "config",
    "train": "training",
    "TrainResult": "training",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module = importlib.import_module(f"d2cbrl.{_LAZY[name]}")
        return getattr(module, name)
    raise AttributeError(f"module 'd2cbrl' has no attribute {name!r}")
