"""D²CBRL-DQN: distributed case-based reasoning + DQN for decentralized multi-agent RL.

>>> from d2cbrl import TrainConfig, train
>>> result = train(TrainConfig(algo="d2cbrl", episodes=300, seed=0))   # doctest: +SKIP

``TrainConfig`` and ``train`` are loaded lazily, so ``import d2cbrl.env`` (or ``d2cbrl.cbr``)
never pulls in torch.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"
__all__ = ["EnvConfig", "TrainConfig", "TrainResult", "__version__", "train"]

if TYPE_CHECKING:
    from d2cbrl.config import EnvConfig, TrainConfig
    from d2cbrl.train import TrainResult, train


def __getattr__(name: str) -> Any:
    if name in ("TrainConfig", "EnvConfig"):
        from d2cbrl import config

        return getattr(config, name)
    if name in ("train", "TrainResult"):
        from d2cbrl import train as train_module

        return getattr(train_module, name)
    raise AttributeError(f"module 'd2cbrl' has no attribute {name!r}")
