"""The RL policy component (paper Section V-B): per-agent DQNs trained as one batched computation.

- :mod:`~d2cbrl.rl.network`: the Q-network of docs/design.md#dqn, single (:class:`QNetwork`) and
  stacked over N agents (:class:`BatchedQNetwork`).
- :mod:`~d2cbrl.rl.im2col`: the update's forward and hand-written backward of the batched
  network, as im2col gathers and batched matmuls on preallocated buffers.
- :mod:`~d2cbrl.rl.replay`: N per-agent replay ring buffers in shared arrays, and the
  :class:`~d2cbrl.rl.replay.Transition` that is stored in them.
- :mod:`~d2cbrl.rl.loss`: the TD target and the CBR-weighted loss of Eq. 10.
- :mod:`~d2cbrl.rl.dqn`: :class:`BatchedDQN`, acting, storing and updating all agents at once.
"""

from d2cbrl.rl.dqn import BatchedDQN
from d2cbrl.rl.loss import cbr_weighted_td_loss, td_target
from d2cbrl.rl.network import BatchedQNetwork, QNetwork, default_init_, normalise_position
from d2cbrl.rl.replay import BatchedReplay, ReplayBatch, Transition

__all__ = [
    "BatchedDQN",
    "BatchedQNetwork",
    "BatchedReplay",
    "QNetwork",
    "ReplayBatch",
    "Transition",
    "cbr_weighted_td_loss",
    "default_init_",
    "normalise_position",
    "td_target",
]
